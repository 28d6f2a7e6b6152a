// Scene loading: JSON -> validated Scene, with fills expanded (docs/scenes.md).
//
// Everything is read into a local Scene and returned only at the end, so an
// error never leaves a half-built scene behind. All layout arithmetic is done in
// double on the float values that end up in the Scene, and every random number
// comes from std::mt19937_64 (whose output the standard fixes) converted to
// [0, 1) by hand, so a scene expands to the same bytes on every platform.

#include "host/scene.h"

#include <algorithm>
#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "host/errors.h"

namespace hetsim {
namespace {

using nlohmann::json;

constexpr std::uint64_t kMaxSmall = 100'000'000;
constexpr std::uint64_t kMaxLarge = 10'000'000;
constexpr int kLargeAttempts = 10'000;
constexpr std::size_t kMaxValueText = 60;

// ---------------------------------------------------------------------------
// Text helpers for messages.

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

std::string fmt_count(std::uint64_t n) {  // 100000000 -> 100,000,000
  std::string digits = std::to_string(n), out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

std::string fmt_point(std::array<float, 2> p) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "[%g, %g]", double(p[0]), double(p[1]));
  return buf;
}

// The offending value as JSON text, cut short so one huge array cannot flood
// the message (without splitting a UTF-8 sequence).
std::string value_text(const json& v) {
  std::string s = v.dump(-1, ' ', false, json::error_handler_t::replace);
  if (s.size() <= kMaxValueText) return s;
  std::size_t n = kMaxValueText - 3;
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0) == 0x80) --n;
  return s.substr(0, n) + "...";
}

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }
std::string at(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

// ---------------------------------------------------------------------------
// Value rules: a predicate and the words that tell the user what is allowed.

struct Rule {
  bool (*ok)(double);
  const char* reason;
};
constexpr Rule kAnyNumber{[](double) { return true; }, ""};
constexpr Rule kPositive{[](double x) { return x > 0; }, "must be > 0"};
constexpr Rule kNonNegative{[](double x) { return x >= 0; }, "must be >= 0"};
constexpr Rule kUnitClosed{[](double x) { return x >= 0 && x <= 1; }, "must be in [0, 1]"};
constexpr Rule kUnitHalfOpen{[](double x) { return x >= 0 && x < 1; }, "must be in [0, 1)"};

// ---------------------------------------------------------------------------
// Typed, path-aware access to the JSON tree. Every failure names the file,
// the field path and the value.

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void fail(const std::string& path, const json* value, const std::string& reason) const {
    throw SceneError(source_, path, value ? value_text(*value) : "", reason);
  }

  // An object whose keys all come from `allowed`.
  const json& object(const json& v, const std::string& path, std::initializer_list<const char*> allowed) const {
    if (!v.is_object()) fail(path, &v, "must be an object");
    for (const auto& [key, child] : v.items()) {
      bool known = std::any_of(allowed.begin(), allowed.end(), [&](const char* a) { return key == a; });
      if (!known) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail(join(path, key), &child, "unknown field (expected one of: " + list + ")");
      }
    }
    return v;
  }

  // nullptr when the object has no such key.
  static const json* find(const json& obj, const char* key) {
    auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  const json& require(const json& obj, const std::string& path, const char* key) const {
    const json* v = find(obj, key);
    if (!v) fail(join(path, key), nullptr, "missing (required)");
    return *v;
  }

  const json& array(const json& v, const std::string& path, const char* what) const {
    if (!v.is_array()) fail(path, &v, std::string("must be an array of ") + what);
    return v;
  }

  // A finite number that fits in a float, obeying `rule`.
  float number(const json& v, const std::string& path, Rule rule = kAnyNumber) const {
    if (!v.is_number()) fail(path, &v, "must be a number");
    double x = v.get<double>();
    if (!std::isfinite(x)) fail(path, &v, "must be finite");
    // Too big, or so small it would silently become 0 (the first test keeps
    // the cast in range).
    if (std::fabs(x) > FLT_MAX || (x != 0 && static_cast<float>(x) == 0))
      fail(path, &v, "does not fit in a 32-bit float (nonzero magnitudes from 1.4e-45 to 3.4e+38)");
    float f = static_cast<float>(x);
    if (!rule.ok(f)) fail(path, &v, rule.reason);
    return f;
  }

  float required_number(const json& obj, const std::string& path, const char* key, Rule rule) const {
    return number(require(obj, path, key), join(path, key), rule);
  }

  float optional_number(const json& obj, const std::string& path, const char* key, float fallback, Rule rule) const {
    const json* v = find(obj, key);
    return v ? number(*v, join(path, key), rule) : fallback;
  }

  // Exactly N numbers, e.g. a point [x, y]; `what` names the entries.
  template <std::size_t N>
  std::array<float, N> numbers(const json& v, const std::string& path, const char* what) const {
    if (!v.is_array() || v.size() != N) fail(path, &v, "must be an array of " + std::to_string(N) + " numbers " + what);
    std::array<float, N> out{};
    for (std::size_t i = 0; i < N; ++i) out[i] = number(v[i], at(path, i));
    return out;
  }

  std::array<float, 2> optional_point(const json& obj, const std::string& path, const char* key) const {
    const json* v = find(obj, key);
    return v ? numbers<2>(*v, join(path, key), "[x, y]") : std::array<float, 2>{0.0f, 0.0f};
  }

  // A JSON integer (no fraction or exponent) in [lowest, 2^64 - 1]. nlohmann
  // reads integers beyond 64 bits as floats, so one message covers both.
  std::uint64_t integer(const json& v, const std::string& path, std::uint64_t lowest) const {
    bool ok = v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0);
    if (ok && v.get<std::uint64_t>() >= lowest) return v.get<std::uint64_t>();
    fail(path, &v,
         "must be an integer from " + std::to_string(lowest) + " to " +
             std::to_string(std::numeric_limits<std::uint64_t>::max()) + ", written without a fraction or exponent");
  }

 private:
  std::string source_;
};

// ---------------------------------------------------------------------------
// Geometry.

struct Rect {
  double x0, y0, x1, y1;
  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
};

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
    if (disks_.empty()) return false;
    long reach = static_cast<long>(std::ceil((r + max_radius_) / cell_));
    long cx = axis_cell(x, 0, nx_), cy = axis_cell(y, 1, ny_);
    for (long j = std::max(0L, cy - reach); j <= std::min(ny_ - 1, cy + reach); ++j) {
      for (long i = std::max(0L, cx - reach); i <= std::min(nx_ - 1, cx + reach); ++i) {
        for (std::int32_t k = head_[static_cast<std::size_t>(j * nx_ + i)]; k >= 0; k = next_[k]) {
          const Disk& d = disks_[static_cast<std::size_t>(k)];
          if (disks_overlap(x, y, r, d.x, d.y, d.r)) return true;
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

// ---------------------------------------------------------------------------
// The scene reader.

// A validated fill, waiting to be expanded. `spec` points into the parsed
// JSON (alive for the whole read) so expansion errors can quote values.
struct SmallFill {
  const json* spec;
  std::string path;
  Rect rect;
  std::optional<std::uint64_t> count;
  double spacing;
  std::array<float, 2> velocity;
  double jitter;
  std::uint64_t seed;
};

struct LargeFill {
  const json* spec;
  std::string path;
  Rect rect;
  std::uint64_t count;
  double rmin, rmax;
  std::array<float, 2> velocity;
  std::uint64_t seed;
};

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

class SceneReader {
 public:
  explicit SceneReader(const std::string& source) : in_(source) { scene_.source = source; }

  // One use per reader: the scene is moved out at the end.
  Scene read(const json& root) {
    in_.object(root, "", {"domain", "gravity", "dt", "material", "walls", "bodies", "small", "large"});
    read_domain(in_.require(root, "", "domain"));
    scene_.gravity = in_.optional_point(root, "", "gravity");
    if (const json* dt = Reader::find(root, "dt")) scene_.dt = in_.number(*dt, "dt", kPositive);
    read_material(in_.require(root, "", "material"));
    if (const json* walls = Reader::find(root, "walls")) read_walls(*walls);
    if (const json* bodies = Reader::find(root, "bodies")) read_bodies(*bodies);

    // Both sections are validated before anything is expanded; large particles
    // are placed before small fills, which step around them.
    const json* small = Reader::find(root, "small");
    const json* large = Reader::find(root, "large");
    std::vector<SmallFill> small_fills;
    std::vector<LargeFill> large_fills;
    if (small) small_fills = read_small(*small);
    if (large) large_fills = read_large(*large);

    DiskGrid grid = expand_large(large_fills);
    for (std::size_t i = 0; i < small_fills.size(); ++i) expand_small(small_fills[i], i, grid);

    if (scene_.small.empty() && scene_.large.empty())
      in_.fail("", nullptr, "the scene has no particles (give small or large particles or fills)");
    return std::move(scene_);
  }

 private:
  // --- top-level sections --------------------------------------------------

  void read_domain(const json& v) {
    in_.object(v, "domain", {"min", "max"});
    scene_.domain_min = in_.numbers<2>(in_.require(v, "domain", "min"), "domain.min", "[x, y]");
    scene_.domain_max = in_.numbers<2>(in_.require(v, "domain", "max"), "domain.max", "[x, y]");
    if (!(scene_.domain_min[0] < scene_.domain_max[0] && scene_.domain_min[1] < scene_.domain_max[1]))
      in_.fail("domain.max", &v["max"], "must be greater than domain.min " + fmt_point(scene_.domain_min) + " on both axes");
  }

  void read_material(const json& v) {
    in_.object(v, "material", {"stiffness", "restitution", "friction"});
    scene_.material.stiffness = in_.required_number(v, "material", "stiffness", kPositive);
    scene_.material.restitution = in_.required_number(v, "material", "restitution", kUnitClosed);
    scene_.material.friction = in_.optional_number(v, "material", "friction", 0.0f, kNonNegative);
  }

  void read_walls(const json& v) {
    in_.array(v, "walls", "wall groups");
    for (std::size_t g = 0; g < v.size(); ++g) {
      const std::string path = at("walls", g);
      const json& group = in_.object(v[g], path, {"segments", "motion"});
      const std::string seg_path = join(path, "segments");
      const json& segs = in_.array(in_.require(group, path, "segments"), seg_path, "segments [ax, ay, bx, by]");
      if (segs.empty()) in_.fail(seg_path, &segs, "must hold at least one segment [ax, ay, bx, by]");
      WallGroup out;
      for (std::size_t s = 0; s < segs.size(); ++s) {
        auto [ax, ay, bx, by] = in_.numbers<4>(segs[s], at(seg_path, s), "[ax, ay, bx, by]");
        if (ax == bx && ay == by) in_.fail(at(seg_path, s), &segs[s], "has zero length (its two end points are equal)");
        out.segments.push_back({{ax, ay}, {bx, by}});
      }
      if (const json* m = Reader::find(group, "motion")) out.motion = read_motion(*m, join(path, "motion"));
      scene_.walls.push_back(std::move(out));
    }
  }

  WallMotion read_motion(const json& v, const std::string& path) const {
    in_.object(v, path, {"pivot", "velocity", "angular_velocity_deg", "translation_amplitude", "rotation_amplitude_deg",
                         "period", "phase_deg"});
    auto radians = [](float deg) { return static_cast<float>(deg * (std::numbers::pi / 180.0)); };
    WallMotion m;
    m.pivot = in_.optional_point(v, path, "pivot");
    m.velocity = in_.optional_point(v, path, "velocity");
    m.angular_velocity = radians(in_.optional_number(v, path, "angular_velocity_deg", 0.0f, kAnyNumber));
    m.translation_amplitude = in_.optional_point(v, path, "translation_amplitude");
    m.rotation_amplitude = radians(in_.optional_number(v, path, "rotation_amplitude_deg", 0.0f, kAnyNumber));
    m.period = in_.optional_number(v, path, "period", 0.0f, kNonNegative);
    m.phase = radians(in_.optional_number(v, path, "phase_deg", 0.0f, kAnyNumber));
    bool oscillates = m.translation_amplitude[0] != 0 || m.translation_amplitude[1] != 0 || m.rotation_amplitude != 0;
    if (oscillates && m.period <= 0)
      in_.fail(join(path, "period"), Reader::find(v, "period"),
               "must be > 0 when translation_amplitude or rotation_amplitude_deg is nonzero");
    return m;
  }

  // Box2D welds polygon vertices closer than half its linear slop (5 mm), so
  // shorter edges would silently change the shape.
  static constexpr float kMinBodyEdge = 0.005f;

  void read_bodies(const json& v) {
    in_.array(v, "bodies", "rigid bodies");
    for (std::size_t b = 0; b < v.size(); ++b) {
      const std::string path = at("bodies", b);
      const json& body = in_.object(v[b], path,
                                    {"shape", "size", "vertices", "radius", "position", "angle_deg", "velocity",
                                     "angular_velocity_deg", "density", "friction", "restitution"});
      RigidBody out;
      const json& shape = in_.require(body, path, "shape");
      const std::string shape_path = join(path, "shape");
      const std::string name = shape.is_string() ? shape.get<std::string>() : "";
      auto allow_only = [&](const char* key) {
        for (const char* other : {"size", "vertices", "radius"})
          if (std::strcmp(other, key) != 0 && Reader::find(body, other))
            in_.fail(join(path, other), Reader::find(body, other), "does not apply to shape '" + name + "' (give " + key + ")");
      };
      if (name == "box") {
        allow_only("size");
        const std::string size_path = join(path, "size");
        auto [w, h] = in_.numbers<2>(in_.require(body, path, "size"), size_path, "[width, height]");
        if (!(w >= kMinBodyEdge && h >= kMinBodyEdge))
          in_.fail(size_path, &body["size"], "both sides must be >= " + fmt(kMinBodyEdge) + " m (Box2D's smallest edge)");
        out.shape = BodyShape::box;
        out.vertices = {{-w / 2, -h / 2}, {w / 2, -h / 2}, {w / 2, h / 2}, {-w / 2, h / 2}};
      } else if (name == "polygon") {
        allow_only("vertices");
        out.shape = BodyShape::polygon;
        out.vertices = read_polygon(in_.require(body, path, "vertices"), join(path, "vertices"));
      } else if (name == "circle") {
        allow_only("radius");
        out.shape = BodyShape::circle;
        out.radius = in_.required_number(body, path, "radius", kPositive);
        if (out.radius < kMinBodyEdge)
          in_.fail(join(path, "radius"), &body["radius"], "must be >= " + fmt(kMinBodyEdge) + " m (Box2D's smallest size)");
      } else {
        in_.fail(shape_path, &shape, "must be \"box\", \"polygon\" or \"circle\"");
      }
      auto radians = [](float deg) { return static_cast<float>(deg * (std::numbers::pi / 180.0)); };
      const std::string position_path = join(path, "position");
      out.position = in_.numbers<2>(in_.require(body, path, "position"), position_path, "[x, y]");
      check_in_domain(out.position[0], out.position[1], position_path, body["position"]);
      out.angle = radians(in_.optional_number(body, path, "angle_deg", 0.0f, kAnyNumber));
      out.velocity = in_.optional_point(body, path, "velocity");
      out.angular_velocity = radians(in_.optional_number(body, path, "angular_velocity_deg", 0.0f, kAnyNumber));
      out.density = in_.required_number(body, path, "density", kPositive);
      out.friction = in_.optional_number(body, path, "friction", scene_.material.friction, kNonNegative);
      out.restitution = in_.optional_number(body, path, "restitution", scene_.material.restitution, kUnitClosed);
      scene_.bodies.push_back(std::move(out));
    }
  }

  // 3 to 8 points (Box2D's limit) of a strictly convex polygon, in either
  // winding; returned counter-clockwise.
  std::vector<std::array<float, 2>> read_polygon(const json& v, const std::string& path) const {
    if (!v.is_array() || v.size() < 3 || v.size() > 8)
      in_.fail(path, &v, "must be an array of 3 to 8 points [x, y] (Box2D's polygon limit)");
    std::vector<std::array<float, 2>> points;
    for (std::size_t i = 0; i < v.size(); ++i) points.push_back(in_.numbers<2>(v[i], at(path, i), "[x, y]"));
    const std::size_t n = points.size();
    auto edge = [&](std::size_t i) {
      const auto& a = points[i];
      const auto& b = points[(i + 1) % n];
      return std::array<double, 2>{double(b[0]) - a[0], double(b[1]) - a[1]};
    };
    double area2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto& a = points[i];
      const auto& b = points[(i + 1) % n];
      area2 += double(a[0]) * b[1] - double(b[0]) * a[1];
      const auto e = edge(i);
      if (std::hypot(e[0], e[1]) < kMinBodyEdge)
        in_.fail(at(path, (i + 1) % n), &v[(i + 1) % n],
                 "is closer than " + fmt(kMinBodyEdge) + " m to the point before it (Box2D would merge them)");
    }
    const double sign = area2 > 0 ? 1.0 : -1.0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto e0 = edge(i), e1 = edge((i + 1) % n);
      if (sign * (e0[0] * e1[1] - e0[1] * e1[0]) <= 0)
        in_.fail(at(path, (i + 1) % n), &v[(i + 1) % n], "makes the polygon non-convex or degenerate (Box2D needs a strictly convex polygon)");
    }
    if (sign < 0) std::reverse(points.begin(), points.end());
    return points;
  }

  // Whether a disk overlaps a body (particle fills leave bodies free).
  bool overlaps_body(double x, double y, double r) const {
    for (const RigidBody& b : scene_.bodies) {
      const double c = std::cos(double(b.angle)), sn = std::sin(double(b.angle));
      // The disk's centre in the body's frame.
      const double dx = x - b.position[0], dy = y - b.position[1];
      const double lx = c * dx + sn * dy, ly = -sn * dx + c * dy;
      if (b.shape == BodyShape::circle) {
        if (std::hypot(lx, ly) < r + b.radius) return true;
        continue;
      }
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
      if (inside || nearest < r) return true;
    }
    return false;
  }

  std::vector<SmallFill> read_small(const json& v) {
    in_.object(v, "small", {"radius", "density", "particles", "fills"});
    scene_.small_radius = in_.required_number(v, "small", "radius", kPositive);
    scene_.small_density = in_.required_number(v, "small", "density", kPositive);
    if (const json* list = Reader::find(v, "particles")) {
      in_.array(*list, "small.particles", "particles [x, y, vx, vy]");
      check_room(0, list->size(), kMaxSmall, "small", "small.particles", list);
      for (std::size_t i = 0; i < list->size(); ++i) {
        const std::string path = at("small.particles", i);
        auto [x, y, vx, vy] = in_.numbers<4>((*list)[i], path, "[x, y, vx, vy]");
        check_in_domain(x, y, path, (*list)[i]);
        scene_.small.push_back({x, y, vx, vy});
      }
    }
    std::vector<SmallFill> fills;
    for_each_fill(v, "small", [&](const json& f, const std::string& path) { fills.push_back(read_small_fill(f, path)); });
    return fills;
  }

  SmallFill read_small_fill(const json& v, const std::string& path) const {
    in_.object(v, path, {"rect", "count", "spacing", "velocity", "jitter", "seed"});
    SmallFill f;
    f.spec = &v;
    f.path = path;
    f.rect = read_rect(v, path);
    if (const json* c = Reader::find(v, "count")) f.count = in_.integer(*c, join(path, "count"), 1);
    double diameter = 2.0 * scene_.small_radius;
    f.spacing = in_.optional_number(v, path, "spacing", static_cast<float>(diameter), kPositive);
    if (f.spacing < diameter)
      in_.fail(join(path, "spacing"), Reader::find(v, "spacing"),
               "must be >= 2 * small.radius = " + fmt(diameter) + ", or the particles would start overlapping");
    f.velocity = in_.optional_point(v, path, "velocity");
    f.jitter = in_.optional_number(v, path, "jitter", 0.0f, kUnitHalfOpen);
    f.seed = read_seed(v, path);
    return f;
  }

  std::vector<LargeFill> read_large(const json& v) {
    in_.object(v, "large", {"density", "particles", "fills"});
    scene_.large_density = in_.required_number(v, "large", "density", kPositive);
    if (const json* list = Reader::find(v, "particles")) {
      in_.array(*list, "large.particles", "particles [x, y, vx, vy, r]");
      check_room(0, list->size(), kMaxLarge, "large", "large.particles", list);
      for (std::size_t i = 0; i < list->size(); ++i) {
        const std::string path = at("large.particles", i);
        auto [x, y, vx, vy, r] = in_.numbers<5>((*list)[i], path, "[x, y, vx, vy, r]");
        if (!(r > 0)) in_.fail(at(path, 4), &(*list)[i][4], "radius must be > 0");
        check_in_domain(x, y, path, (*list)[i]);
        scene_.large.push_back({x, y, vx, vy, r});
      }
    }
    std::vector<LargeFill> fills;
    std::uint64_t total = scene_.large.size();
    for_each_fill(v, "large", [&](const json& f, const std::string& path) {
      fills.push_back(read_large_fill(f, path));
      check_room(total, fills.back().count, kMaxLarge, "large", join(path, "count"), &f["count"]);
      total += fills.back().count;
    });
    return fills;
  }

  LargeFill read_large_fill(const json& v, const std::string& path) const {
    in_.object(v, path, {"rect", "count", "radius", "seed", "velocity"});
    LargeFill f;
    f.spec = &v;
    f.path = path;
    f.rect = read_rect(v, path);
    f.count = in_.integer(in_.require(v, path, "count"), join(path, "count"), 1);
    const std::string rpath = join(path, "radius");
    const json& r = in_.require(v, path, "radius");
    if (r.is_array()) {
      auto [rmin, rmax] = in_.numbers<2>(r, rpath, "[rmin, rmax]");
      if (!(0 < rmin && rmin <= rmax)) in_.fail(rpath, &r, "must satisfy 0 < rmin <= rmax");
      f.rmin = rmin;
      f.rmax = rmax;
    } else if (r.is_number()) {
      f.rmin = f.rmax = in_.number(r, rpath, kPositive);
    } else {
      in_.fail(rpath, &r, "must be a number or an array of 2 numbers [rmin, rmax]");
    }
    for (double extent : {f.rect.width(), f.rect.height()})
      if (extent < 2 * f.rmax)
        in_.fail(join(path, "rect"), &v["rect"], "is too small for the radius: each side must be >= 2 * rmax = " + fmt(2 * f.rmax));
    f.velocity = in_.optional_point(v, path, "velocity");
    f.seed = read_seed(v, path);
    // Cheap bound so an absurd count fails at once instead of after a long search.
    double least_area = static_cast<double>(f.count) * std::numbers::pi * f.rmin * f.rmin;
    if (least_area > f.rect.width() * f.rect.height())
      in_.fail(join(path, "count"), &v["count"],
               "cannot fit: " + fmt_count(f.count) + " disks of radius >= " + fmt(f.rmin) + " cover more area than the rect");
    return f;
  }

  // --- shared pieces ------------------------------------------------------

  template <class F>
  void for_each_fill(const json& section, const std::string& section_path, F&& read_one) const {
    const json* fills = Reader::find(section, "fills");
    if (!fills) return;
    const std::string path = join(section_path, "fills");
    in_.array(*fills, path, "fill objects");
    for (std::size_t i = 0; i < fills->size(); ++i) read_one((*fills)[i], at(path, i));
  }

  // [x0, y0, x1, y1] with x0 < x1, y0 < y1, inside the domain.
  Rect read_rect(const json& fill, const std::string& fill_path) const {
    const std::string path = join(fill_path, "rect");
    const json& v = in_.require(fill, fill_path, "rect");
    auto [x0, y0, x1, y1] = in_.numbers<4>(v, path, "[x0, y0, x1, y1]");
    if (!(x0 < x1 && y0 < y1)) in_.fail(path, &v, "must have x0 < x1 and y0 < y1");
    const auto& lo = scene_.domain_min;
    const auto& hi = scene_.domain_max;
    if (x0 < lo[0] || y0 < lo[1] || x1 > hi[0] || y1 > hi[1])
      in_.fail(path, &v, "must lie inside the domain " + fmt_point(lo) + ".." + fmt_point(hi));
    return {x0, y0, x1, y1};
  }

  std::uint64_t read_seed(const json& fill, const std::string& fill_path) const {
    const json* s = Reader::find(fill, "seed");
    return s ? in_.integer(*s, join(fill_path, "seed"), 0) : 1;
  }

  void check_in_domain(float x, float y, const std::string& path, const json& value) const {
    const auto& lo = scene_.domain_min;
    const auto& hi = scene_.domain_max;
    if (x < lo[0] || x > hi[0] || y < lo[1] || y > hi[1])
      in_.fail(path, &value, "center lies outside the domain " + fmt_point(lo) + ".." + fmt_point(hi));
  }

  // Adding `more` particles to `used` (<= limit) must stay within `limit`;
  // written so that an absurd `more` cannot wrap around.
  void check_room(std::uint64_t used, std::uint64_t more, std::uint64_t limit, const char* kind,
                  const std::string& path, const json* value) const {
    if (more > limit - used)
      in_.fail(path, value,
               "too many " + std::string(kind) + " particles: " + fmt_count(used) + " already + " + fmt_count(more) +
                   " exceeds the limit of " + fmt_count(limit));
  }

  // --- expansion ------------------------------------------------------------

  DiskGrid expand_large(const std::vector<LargeFill>& fills) {
    double max_radius = 0;
    std::size_t expected = scene_.large.size();
    for (const LargeParticle& p : scene_.large) max_radius = std::max(max_radius, double(p.radius));
    for (const LargeFill& f : fills) {
      max_radius = std::max(max_radius, f.rmax);
      expected += f.count;
    }
    DiskGrid grid(scene_.domain_min, scene_.domain_max, max_radius, expected);
    for (const LargeParticle& p : scene_.large) grid.insert(p);
    scene_.large.reserve(expected);
    for (std::size_t i = 0; i < fills.size(); ++i) expand_large_fill(fills[i], i, grid);
    return grid;
  }

  // Random sequential placement: the radius is drawn once per particle (so the
  // radii stay uniform however crowded the rect), the center up to
  // kLargeAttempts times until it overlaps no disk placed so far.
  void expand_large_fill(const LargeFill& f, std::size_t index, DiskGrid& grid) {
    std::mt19937_64 rng = fill_rng(f.seed, FillKind::large, index);
    for (std::uint64_t placed = 0; placed < f.count; ++placed) {
      float r = static_cast<float>(f.rmin + uniform01(rng) * (f.rmax - f.rmin));
      bool done = false;
      for (int attempt = 0; attempt < kLargeAttempts && !done; ++attempt) {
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
      check_room(scene_.small.size(), *f.count, kMaxSmall, "small", count_path, count_json);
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

    std::uint64_t taken = 0;
    for (std::uint64_t j = 0; j < ny && taken < wanted; ++j) {
      for (std::uint64_t i = 0; i < nx && taken < wanted; ++i) {
        double cx = f.rect.x0 + s / 2 + static_cast<double>(i) * s;
        double cy = f.rect.y0 + s / 2 + static_cast<double>(j) * s;
        float x = static_cast<float>(jittered(cx, f.rect.x0, f.rect.x1));
        float y = static_cast<float>(jittered(cy, f.rect.y0, f.rect.y1));
        if (grid.overlaps(x, y, r) || overlaps_body(x, y, r)) continue;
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

  Reader in_;
  Scene scene_;
};

// nlohmann keeps the last of two equal keys without a word; a scene with a
// field given twice is almost always a mistake, so reject it. The parser's
// events are followed to know the path of the repeated key.
json parse_json(const std::string& text, const std::string& source) {
  struct Open {  // a container being parsed, and where inside it we are
    bool is_array = false;
    std::size_t index = 0;        // arrays: the element being read
    std::string key;              // objects: the member being read
    std::set<std::string> keys;   // objects: members seen so far
  };
  std::vector<Open> open;
  auto enter = [&](bool is_array) {
    open.emplace_back();
    open.back().is_array = is_array;
  };
  auto element_done = [&] {
    if (!open.empty() && open.back().is_array) ++open.back().index;
  };
  auto reject_duplicates = [&](int, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start: enter(false); break;
      case json::parse_event_t::array_start: enter(true); break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        open.pop_back();
        element_done();
        break;
      case json::parse_event_t::value: element_done(); break;
      case json::parse_event_t::key: {
        Open& top = open.back();
        top.key = parsed.get<std::string>();
        if (!top.keys.insert(top.key).second) {
          std::string path;
          for (const Open& o : open) path = o.is_array ? at(path, o.index) : join(path, o.key);
          throw SceneError(source, path, "", "given twice in one object (each field may appear only once)");
        }
        break;
      }
    }
    return true;
  };
  try {
    return json::parse(text, reject_duplicates);
  } catch (const json::exception& e) {
    // Drop nlohmann's "[json.exception.parse_error.101] " tag; keep the position.
    std::string what = e.what();
    if (auto close = what.find("] "); what.starts_with("[json.exception.") && close != std::string::npos)
      what.erase(0, close + 2);
    throw SceneError(source, "", "", "invalid JSON: " + what);
  }
}

}  // namespace

const char* body_shape_name(BodyShape shape) {
  switch (shape) {
    case BodyShape::box: return "box";
    case BodyShape::polygon: return "polygon";
    case BodyShape::circle: return "circle";
  }
  return "?";
}

Scene parse_scene(const std::string& json_text, const std::string& source_name) {
  json root = parse_json(json_text, source_name);
  return SceneReader(source_name).read(root);
}

Scene load_scene(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (!file) throw SceneError(path, "", "", std::string("cannot open the scene file: ") + std::strerror(errno));
  std::string text;
  char buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, file)) > 0) text.append(buf, n);
  int read_error = std::ferror(file) ? errno : 0;
  std::fclose(file);
  if (read_error) throw SceneError(path, "", "", std::string("cannot read the scene file: ") + std::strerror(read_error));
  return parse_scene(text, path);
}

}  // namespace hetsim
