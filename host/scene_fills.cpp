#include "host/scene_fills.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace hetsim::scene_detail {
namespace {

constexpr int kLargeAttempts = 10'000;

// ---------------------------------------------------------------------------
// Geometry.

bool disks_overlap(double ax, double ay, double ar, double bx, double by, double br) {
  double dx = ax - bx, dy = ay - by, rr = ar + br;
  return dx * dx + dy * dy < rr * rr;  // touching is allowed
}

// Uniform bucket grid over the large disks: each disk is filed under the cell
// of its center, and a query visits every cell within reach of (query radius +
// largest radius). Cells are at least a large diameter wide, but never so
// small that the grid would have many more cells than disks.
class DiskGrid {
 public:
  DiskGrid(std::array<float, 2> lo, std::array<float, 2> hi, double max_radius, std::size_t expected)
      : lo_{lo[0], lo[1]}, max_radius_(max_radius) {
    double w = hi[0] - lo[0], h = hi[1] - lo[1];
    double cells = 2.0 * static_cast<double>(expected) + 64.0;
    cell_ = std::max({2.0 * max_radius, std::sqrt(w * h / cells), std::max(w, h) / cells});
    nx_ = static_cast<long>(std::ceil(w / cell_)) + 1;
    ny_ = static_cast<long>(std::ceil(h / cell_)) + 1;
    head_.assign(static_cast<std::size_t>(nx_ * ny_), -1);
    disks_.reserve(expected);
    next_.reserve(expected);
  }

  void insert(const LargeParticle& p) {
    std::size_t c = cell_of(p.x, p.y);
    disks_.push_back({p.x, p.y, p.radius});
    next_.push_back(head_[c]);
    head_[c] = static_cast<std::int32_t>(disks_.size() - 1);
  }

  bool overlaps(double x, double y, double r) const {
    return any_overlapping(x, y, r, [](std::size_t) { return true; });
  }

  // Whether hit(k) holds for a disk k (in insertion order) that overlaps
  // the query disk.
  template <class Hit>
  bool any_overlapping(double x, double y, double r, Hit&& hit) const {
    if (disks_.empty()) return false;
    long reach = static_cast<long>(std::ceil((r + max_radius_) / cell_));
    long cx = axis_cell(x, 0, nx_), cy = axis_cell(y, 1, ny_);
    for (long j = std::max(0L, cy - reach); j <= std::min(ny_ - 1, cy + reach); ++j) {
      for (long i = std::max(0L, cx - reach); i <= std::min(nx_ - 1, cx + reach); ++i) {
        for (std::int32_t k = head_[static_cast<std::size_t>(j * nx_ + i)]; k >= 0; k = next_[k]) {
          const Disk& d = disks_[static_cast<std::size_t>(k)];
          if (disks_overlap(x, y, r, d.x, d.y, d.r) && hit(static_cast<std::size_t>(k))) return true;
        }
      }
    }
    return false;
  }

 private:
  struct Disk {
    float x, y, r;
  };
  long axis_cell(double v, int axis, long n) const {
    return std::clamp(static_cast<long>(std::floor((v - lo_[axis]) / cell_)), 0L, n - 1);
  }
  std::size_t cell_of(double x, double y) const {
    return static_cast<std::size_t>(axis_cell(y, 1, ny_) * nx_ + axis_cell(x, 0, nx_));
  }

  double lo_[2];
  double max_radius_;
  double cell_;
  long nx_, ny_;
  std::vector<std::int32_t> head_, next_;
  std::vector<Disk> disks_;
};

// ---------------------------------------------------------------------------
// Deterministic randomness.

// splitmix64 finalizer: spreads nearby seeds and fill indices far apart.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

enum class FillKind : std::uint64_t { small = 1, large = 2 };

std::mt19937_64 fill_rng(std::uint64_t seed, FillKind kind, std::size_t index) {
  return std::mt19937_64(mix(seed ^ mix((static_cast<std::uint64_t>(kind) << 32) + index)));
}

// Uniform in [0, 1) from the top 53 bits: exact, hence identical everywhere.
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1p-53; }

// Number of lattice centers lo + s/2 + i*s (i >= 0) with center + r <= hi,
// saturating at `limit`. The estimate is corrected with the exact test the
// enumeration uses, so the two never disagree by a rounding.
std::uint64_t lattice_count(double lo, double hi, double s, double r, std::uint64_t limit) {
  auto fits = [&](double i) { return lo + s / 2 + i * s + r <= hi; };
  double n = std::floor((hi - r - lo - s / 2) / s) + 1;
  if (!(n > 0)) n = 0;
  if (n >= static_cast<double>(limit)) return limit;
  while (n > 0 && !fits(n - 1)) --n;
  while (fits(n)) ++n;
  return static_cast<std::uint64_t>(n);
}

// ---------------------------------------------------------------------------
// Expansion: one use per scene read.

class FillExpander {
 public:
  FillExpander(Scene& scene, const Reader& in)
      : scene_(scene), in_(in), body_grid_(scene.domain_min, scene.domain_max, bounding_radius(scene.bodies), scene.bodies.size()) {
    for (const RigidBody& b : scene_.bodies) {
      body_turns_.push_back({std::cos(double(b.angle)), std::sin(double(b.angle))});
      body_grid_.insert({b.position[0], b.position[1], 0.0f, 0.0f, bounding_radius(b)});
    }
  }

  DiskGrid expand_large(const std::vector<LargeFill>& fills) {
    double max_radius = 0;
    std::size_t expected = scene_.large.size();
    for (const LargeParticle& p : scene_.large) max_radius = std::max(max_radius, double(p.radius));
    std::uint64_t filled = 0;
    for (const LargeFill& f : fills) {
      max_radius = std::max(max_radius, f.rmax);
      expected += f.count;
      filled += f.count;
    }
    large_tries_ = kLargeTriesFixed + kLargeTriesPerParticle * filled;
    DiskGrid grid(scene_.domain_min, scene_.domain_max, max_radius, expected);
    for (const LargeParticle& p : scene_.large) grid.insert(p);
    scene_.large.reserve(expected);
    for (std::size_t i = 0; i < fills.size(); ++i) expand_large_fill(fills[i], i, grid);
    return grid;
  }

  // Random sequential placement: the radius is drawn once per particle (so the
  // radii stay uniform however crowded the rect), the center up to
  // kLargeAttempts times until it overlaps no disk placed so far. All large
  // fills of a scene share large_tries_, so a fill that jams only after many
  // particles each took thousands of tries fails in time proportional to
  // its count (minutes before).
  void expand_large_fill(const LargeFill& f, std::size_t index, DiskGrid& grid) {
    std::mt19937_64 rng = fill_rng(f.seed, FillKind::large, index);
    for (std::uint64_t placed = 0; placed < f.count; ++placed) {
      float r = static_cast<float>(f.rmin + uniform01(rng) * (f.rmax - f.rmin));
      bool done = false;
      for (int attempt = 0; attempt < kLargeAttempts && !done; ++attempt) {
        if (large_tries_ == 0)
          in_.fail(join(f.path, "count"), &(*f.spec)["count"],
                   "placed only " + fmt_count(placed) + " of " + fmt_count(f.count) +
                       "; the rect is too crowded (the large fills used up their " + fmt_count(kLargeTriesFixed) + " + " +
                       std::to_string(kLargeTriesPerParticle) +
                       " per particle random tries; enlarge the rect or lower the count)");
        --large_tries_;
        float x = static_cast<float>(f.rect.x0 + r + uniform01(rng) * (f.rect.width() - 2.0 * r));
        float y = static_cast<float>(f.rect.y0 + r + uniform01(rng) * (f.rect.height() - 2.0 * r));
        if (grid.overlaps(x, y, r) || overlaps_body(x, y, r)) continue;
        LargeParticle p{x, y, f.velocity[0], f.velocity[1], r};
        grid.insert(p);
        scene_.large.push_back(p);
        done = true;
      }
      if (!done)
        in_.fail(join(f.path, "count"), &(*f.spec)["count"],
                 "placed only " + fmt_count(placed) + " of " + fmt_count(f.count) + "; the rect is too crowded (" +
                     std::to_string(kLargeAttempts) + " random tries found no free spot; enlarge the rect or lower the count)");
    }
  }

  // Square lattice, row-major from the bottom-left; jitter moves each point by
  // less than half the gap between neighbours, so disks never overlap.
  void expand_small(const SmallFill& f, std::size_t index, const DiskGrid& grid) {
    const double r = scene_.small_radius, s = f.spacing;
    const std::string count_path = join(f.path, "count"), rect_path = join(f.path, "rect");
    const json* count_json = Reader::find(*f.spec, "count");
    const json* rect_json = &(*f.spec)["rect"];
    // Upper bound on what fits (large particles ignored), known before
    // enumerating anything. Each axis saturates just above the limit, so the
    // product cannot overflow; the room check comes first, so a saturated
    // bound never reaches a message.
    const std::uint64_t room = kMaxSmall - scene_.small.size();
    const std::uint64_t nx = lattice_count(f.rect.x0, f.rect.x1, s, r, kMaxSmall + 1);
    const std::uint64_t ny = lattice_count(f.rect.y0, f.rect.y1, s, r, kMaxSmall + 1);
    const std::uint64_t points = nx * ny;
    if (f.count) {
      check_room(in_, scene_.small.size(), *f.count, kMaxSmall, "small", count_path, count_json);
      if (*f.count > points)
        in_.fail(count_path, count_json, "the rect holds at most " + fmt_count(points) + " particles at spacing " + fmt(s));
    } else if (points > room) {
      in_.fail(rect_path, rect_json,
               "holds more particles at spacing " + fmt(s) + " than the " + fmt_count(room) +
                   " left under the limit of " + fmt_count(kMaxSmall) +
                   " small particles; give a count or a larger spacing");
    }

    const std::uint64_t wanted = f.count ? *f.count : points;
    const double shift = f.jitter * (s - 2 * r) / 2;  // largest displacement per axis
    std::mt19937_64 rng = fill_rng(f.seed, FillKind::small, index);
    auto jittered = [&](double c, double lo, double hi) {
      if (shift == 0) return c;
      // Clamping pulls a point back toward its lattice site, so it keeps the
      // no-overlap margin while its disk stays inside the rect.
      return std::clamp(c + (2 * uniform01(rng) - 1) * shift, lo + r, hi - r);
    };

    // The walk takes at most kMaxSmall points and skips at most
    // kMaxSkippedLatticePoints.
    std::uint64_t taken = 0, skipped = 0;
    for (std::uint64_t j = 0; j < ny && taken < wanted; ++j) {
      for (std::uint64_t i = 0; i < nx && taken < wanted; ++i) {
        if (skipped == kMaxSkippedLatticePoints)
          in_.fail(f.count ? count_path : rect_path, f.count ? count_json : rect_json,
                   "the rect holds only " + fmt_count(taken) + " particles at spacing " + fmt(s) + " before " +
                       fmt_count(kMaxSkippedLatticePoints) +
                       " of its lattice points are found covered by large particles or bodies (a fill skips at "
                       "most that many); shrink the rect to where the particles should go");
        double cx = f.rect.x0 + s / 2 + static_cast<double>(i) * s;
        double cy = f.rect.y0 + s / 2 + static_cast<double>(j) * s;
        float x = static_cast<float>(jittered(cx, f.rect.x0, f.rect.x1));
        float y = static_cast<float>(jittered(cy, f.rect.y0, f.rect.y1));
        if (grid.overlaps(x, y, r) || overlaps_body(x, y, r)) {
          ++skipped;
          continue;
        }
        scene_.small.push_back({x, y, f.velocity[0], f.velocity[1]});
        ++taken;
      }
    }
    if (f.count && taken < *f.count)
      in_.fail(count_path, count_json,
               "the rect holds only " + fmt_count(taken) + " particles at spacing " + fmt(s) +
                   " after leaving room for large particles and bodies");
    if (taken == 0)
      in_.fail(rect_path, rect_json,
               "holds no particle at spacing " + fmt(s) + " (too small, or covered by large particles or bodies)");
  }

 private:
  // A disk around the body's position holding all of it, padded so float
  // rounding never makes it smaller: only bodies whose disk the query
  // overlaps are tested exactly.
  static float bounding_radius(const RigidBody& b) {
    double reach = b.radius;
    for (const auto& v : b.vertices) reach = std::max(reach, std::hypot(double(v[0]), double(v[1])));
    return static_cast<float>(reach * (1 + 1e-5) + 1e-6);
  }
  static double bounding_radius(const std::vector<RigidBody>& bodies) {
    double largest = 0;
    for (const RigidBody& b : bodies) largest = std::max(largest, double(bounding_radius(b)));
    return largest;
  }

  // Whether a disk overlaps a body (particle fills leave bodies free). The
  // grid of bounding disks keeps the work per disk independent of how many
  // bodies are far away.
  bool overlaps_body(double x, double y, double r) const {
    return body_grid_.any_overlapping(x, y, r, [&](std::size_t k) { return overlaps_body(k, x, y, r); });
  }

  bool overlaps_body(std::size_t k, double x, double y, double r) const {
    const RigidBody& b = scene_.bodies[k];
    const double c = body_turns_[k][0], sn = body_turns_[k][1];
    // The disk's centre in the body's frame.
    const double dx = x - b.position[0], dy = y - b.position[1];
    const double lx = c * dx + sn * dy, ly = -sn * dx + c * dy;
    if (b.shape == BodyShape::circle) return std::hypot(lx, ly) < r + b.radius;
    bool inside = true;
    double nearest = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < b.vertices.size(); ++i) {
      const auto& p = b.vertices[i];
      const auto& q = b.vertices[(i + 1) % b.vertices.size()];
      const double ex = double(q[0]) - p[0], ey = double(q[1]) - p[1];
      const double px = lx - p[0], py = ly - p[1];
      if (ex * py - ey * px < 0) inside = false;  // right of a CCW edge
      const double t = std::clamp((px * ex + py * ey) / (ex * ex + ey * ey), 0.0, 1.0);
      nearest = std::min(nearest, std::hypot(px - t * ex, py - t * ey));
    }
    return inside || nearest < r;
  }

  Scene& scene_;
  const Reader& in_;
  std::vector<std::array<double, 2>> body_turns_;  // each body's cos and sin, once per scene
  DiskGrid body_grid_;                               // the bodies' bounding disks
  std::uint64_t large_tries_ = 0;  // left for every large fill of the scene
};

}  // namespace

void check_room(const Reader& in, std::uint64_t used, std::uint64_t more, std::uint64_t limit, const char* kind,
                const std::string& path, const json* value) {
  if (more > limit - used)
    in.fail(path, value,
            "too many " + std::string(kind) + " particles: " + fmt_count(used) + " already + " + fmt_count(more) +
                " exceeds the limit of " + fmt_count(limit));
}

void expand_fills(Scene& scene, const std::vector<LargeFill>& large_fills, const std::vector<SmallFill>& small_fills,
                  const Reader& in) {
  FillExpander expander(scene, in);
  DiskGrid grid = expander.expand_large(large_fills);
  for (std::size_t i = 0; i < small_fills.size(); ++i) expander.expand_small(small_fills[i], i, grid);
}

}  // namespace hetsim::scene_detail
