// The liquid drawn as water (see water_renderer.h).
#include "demos/water_renderer.h"

#include <algorithm>
#include <cmath>

#include "scheduler/parallel.h"

namespace hetsim::demo {

namespace {

constexpr std::size_t kRowGrain = 16;  // rows a task: tens of tasks at 720 rows, each long enough to pay
constexpr int kBandRows = 16;           // the splat's rows a task
// A splat reaching fewer cells aliases: a lattice of particles a non-whole
// number of cells apart beats into stripes (measured: 10% deep at a reach
// of 1.2 cells, 1% at 2, none at 2.5), which the blur cannot take out
// without blurring the surface too.
constexpr float kMinReachCells = 2.5f;

// Beer-Lambert by table, no exp() per pixel. Steps of 1/64 layer are finer
// than a colour step.
constexpr float kTableStepsPerLayer = 64.0f;
constexpr float kTableLayers = 16.0f;  // thicker than this shades as this

std::uint8_t to_byte(float v) { return std::uint8_t(std::clamp(int(v + 0.5f), 0, 255)); }

}  // namespace

WaterLayer::WaterLayer(WaterStyle style) : style_(style), tint_(std::size_t(kTableLayers * kTableStepsPerLayer) + 1) {
  for (std::size_t k = 0; k < tint_.size(); ++k) {
    const float t = float(k) / kTableStepsPerLayer;
    for (int c = 0; c < 3; ++c) tint_[k].transmit[c] = std::exp(-style_.absorption[std::size_t(c)] * t);
    tint_[k].scatter = 1.0f - std::exp(-style_.scattering * t);
  }
}

void WaterLayer::draw(const std::vector<ParticleRecord>& particles, const View& view, PixelBuffer target) {
  splat(particles, view, target.width, target.height);
  blur();
  shade(target);
}

void WaterLayer::splat(const std::vector<ParticleRecord>& particles, const View& view, int width, int height) {
  field_.clear();
  field_w_ = field_h_ = 0;
  // Every small particle has the scene's one small radius.
  const auto first_small =
      std::find_if(particles.begin(), particles.end(), [](const ParticleRecord& p) { return p.group == Group::small; });
  if (first_small == particles.end()) return;
  const float radius_px = first_small->radius * view.scale;
  const float spacing_px = 2.0f * radius_px;
  const float reach_px = std::max(kMinReachCells, style_.splat_radii * radius_px);
  // Big particles (a zoomed-in view) get a coarser field: the splat reaches
  // 2.5 to 5 cells, so the passes' cost follows the particle count, not the zoom.
  cell_ = std::max(1, int(reach_px / kMinReachCells));
  const float sigma_px = std::max(1.0f, style_.blur_spacings * spacing_px);
  sigma_cells_ = sigma_px / float(cell_);

  // The centres in pixels, and their box, with room for the splat, the
  // blur's tail and the shading's neighbours, clipped to the picture.
  const float margin = reach_px + std::ceil(3.0f * sigma_px) + float(2 * cell_) + 2.0f;
  centres_.clear();
  float min_x = float(width), max_x = 0.0f, min_y = float(height), max_y = 0.0f;
  for (const ParticleRecord& p : particles) {
    if (p.group != Group::small) continue;
    const float px = view.x(p.x), py = view.y(p.y);
    // Also refuses NaN.
    if (!(px > -margin && px < float(width) + margin && py > -margin && py < float(height) + margin)) continue;
    centres_.push_back({px, py});
    min_x = std::min(min_x, px);
    max_x = std::max(max_x, px);
    min_y = std::min(min_y, py);
    max_y = std::max(max_y, py);
  }
  if (centres_.empty()) return;
  // The box reaches past the picture's edges by the margin: liquid the
  // picture cuts off still reaches the blur, and stays even up to the edge.
  const int past = int(std::ceil(margin));
  x0_ = std::max(-past, int(std::floor(min_x - margin)));
  y0_ = std::max(-past, int(std::floor(min_y - margin)));
  const int x1 = std::min(width + past, int(std::ceil(max_x + margin)));
  const int y1 = std::min(height + past, int(std::ceil(max_y + margin)));
  if (x1 <= x0_ || y1 <= y0_) return;
  field_w_ = (x1 - x0_ + cell_ - 1) / cell_;
  field_h_ = (y1 - y0_ + cell_ - 1) / cell_;
  field_.assign(std::size_t(field_w_) * std::size_t(field_h_), 0.0f);
  blurred_spans_.assign(std::size_t(field_h_), {0, field_w_});  // whole rows until blur() narrows them

  // In cells, cell centres at integers; the rows each centre reaches.
  const float reach = reach_px / float(cell_), inv_reach2 = 1.0f / (reach * reach);
  for (std::array<float, 2>& c : centres_) {
    c[0] = (c[0] - float(x0_)) / float(cell_) - 0.5f;
    c[1] = (c[1] - float(y0_)) / float(cell_) - 0.5f;
  }
  // A footprint: the cell centres within the reach. Centres lie within a
  // reach of the field, so u - reach + kShift > 0 and int() is floor();
  // std::floor and std::ceil are library calls on baseline x86-64, a tenth
  // of the splat's time. Where rounding moves a bound by one, the cell
  // there is a reach away and weighs 0.
  constexpr float kShift = 4.0f * kMinReachCells;
  const auto first_cell = [&](float u) { return int(u - reach + kShift) - int(kShift) + 1; };
  const auto last_cell = [&](float u) { return int(u + reach + kShift) - int(kShift); };

  // Bands of rows, each with the centres that reach it, in the particles'
  // order: the bands fill in parallel, and every cell still sums its
  // particles in one order, the serial one.
  const int bands = (field_h_ + kBandRows - 1) / kBandRows;
  band_start_.assign(std::size_t(bands) + 1, 0);
  const auto band_range = [&](float v) {
    return std::array<int, 2>{std::max(0, first_cell(v)) / kBandRows, std::min(field_h_ - 1, last_cell(v)) / kBandRows};
  };
  for (const std::array<float, 2>& c : centres_) {
    const auto [b0, b1] = band_range(c[1]);
    for (int b = b0; b <= b1; ++b) ++band_start_[std::size_t(b) + 1];
  }
  for (int b = 0; b < bands; ++b) band_start_[std::size_t(b) + 1] += band_start_[std::size_t(b)];
  band_members_.resize(band_start_.back());
  std::vector<std::uint32_t> fill(band_start_.begin(), band_start_.end() - 1);
  for (std::uint32_t k = 0; k < centres_.size(); ++k) {
    const auto [b0, b1] = band_range(centres_[k][1]);
    for (int b = b0; b <= b1; ++b) band_members_[fill[std::size_t(b)]++] = k;
  }

  // A particle adds spacing^2 pixels of one layer; in cells, this share,
  // spread by the weights k(dx) k(dy), k(d) = (1 - d^2/R^2)^2: smooth,
  // compact, near radial, and separable, so a particle costs two short rows
  // of weights and one product a cell.
  const float share = spacing_px * spacing_px / float(cell_ * cell_);
  constexpr int kMaxTaps = 2 * int(2.0f * kMinReachCells) + 1;  // the reach stays under 2 kMinReachCells cells
  parallel::for_range(0, std::size_t(bands), 1, [&](std::size_t band_begin, std::size_t band_end) {
    for (std::size_t b = band_begin; b < band_end; ++b) {
      const int row_begin = int(b) * kBandRows, row_end = std::min(field_h_, row_begin + kBandRows);
      for (std::uint32_t m = band_start_[b]; m < band_start_[b + 1]; ++m) {
        const auto [u, v] = centres_[band_members_[m]];
        const int i0 = first_cell(u), j0 = first_cell(v);
        const int ni = std::min(kMaxTaps, last_cell(u) - i0 + 1), nj = std::min(kMaxTaps, last_cell(v) - j0 + 1);
        float kx[kMaxTaps], ky[kMaxTaps], sum_x = 0.0f, sum_y = 0.0f;
        for (int a = 0; a < ni; ++a) {
          const float d = float(i0 + a) - u, q = std::max(0.0f, 1.0f - d * d * inv_reach2);
          sum_x += kx[a] = q * q;
        }
        for (int c = 0; c < nj; ++c) {
          const float d = float(j0 + c) - v, q = std::max(0.0f, 1.0f - d * d * inv_reach2);
          sum_y += ky[c] = q * q;
        }
        // Normalised over the whole footprint, in the field or not: a
        // particle at the field's edge (well off the picture) loses what
        // falls off it.
        if (sum_x <= 0.0f || sum_y <= 0.0f) continue;  // a reach of 2.5 cells always covers centres
        const float scale = share / (sum_x * sum_y);
        const int a0 = std::max(0, -i0), a1 = std::min(ni, field_w_ - i0);
        for (int row = std::max(row_begin, j0); row < std::min(row_end, j0 + nj); ++row) {
          float* cells = field_.data() + std::size_t(row) * std::size_t(field_w_);
          const float wy = scale * ky[row - j0];
          for (int a = a0; a < a1; ++a) cells[i0 + a] += wy * kx[a];
        }
      }
    }
  }, "water splat");
}

void WaterLayer::blur() {
  if (field_.empty()) return;
  const int reach = int(std::ceil(3.0f * sigma_cells_));
  std::vector<float> weights(std::size_t(2 * reach + 1));
  double sum = 0.0;
  for (int k = -reach; k <= reach; ++k) sum += std::exp(-0.5 * double(k * k) / double(sigma_cells_ * sigma_cells_));
  for (int k = -reach; k <= reach; ++k)
    weights[std::size_t(k + reach)] = float(std::exp(-0.5 * double(k * k) / double(sigma_cells_ * sigma_cells_)) / sum);
  const int w = field_w_, h = field_h_;
  // Each row's cells that hold liquid, [first, last + 1), and what the
  // passes spread them to: the passes skip the box's empty parts (a tilted
  // tank's liquid is a slanted band across its box). Outside the spans every
  // sum would be zero, inside they take the same taps in the same order: the
  // result is the whole-box blur's, bit for bit.
  spans_.resize(std::size_t(h));
  parallel::for_range(0, std::size_t(h), kRowGrain, [&](std::size_t begin, std::size_t end) {
    for (std::size_t j = begin; j < end; ++j) {
      const float* row = field_.data() + j * std::size_t(w);
      int first = 0, last = w - 1;
      while (first < w && row[first] == 0.0f) ++first;
      while (last >= first && row[last] == 0.0f) --last;
      spans_[j] = first < w ? std::array<int, 2>{std::max(0, first - reach), std::min(w, last + 1 + reach)}
                            : std::array<int, 2>{0, 0};
    }
  }, "water blur (spans)");
  scratch_.assign(field_.size(), 0.0f);
  // Each output row from its own inputs, the taps in one order: the result
  // does not depend on the threads. Outside the field counts as empty.
  parallel::for_range(0, std::size_t(h), kRowGrain, [&](std::size_t begin, std::size_t end) {
    for (std::size_t j = begin; j < end; ++j) {
      const auto [a, b] = spans_[j];
      const float* in = field_.data() + j * std::size_t(w);
      float* out = scratch_.data() + j * std::size_t(w);
      for (int k = -reach; k <= reach; ++k) {
        const float wk = weights[std::size_t(k + reach)];
        for (int i = std::max(a, -k); i < std::min(b, w - k); ++i) out[i] += wk * in[i + k];
      }
    }
  }, "water blur (rows)");
  parallel::for_range(0, std::size_t(h), kRowGrain, [&](std::size_t begin, std::size_t end) {
    for (std::size_t j = begin; j < end; ++j) {
      float* out = field_.data() + j * std::size_t(w);
      std::fill(out, out + w, 0.0f);
      int a = w, b = 0;  // the spans of the rows this one gathers
      for (int row = std::max(0, int(j) - reach); row <= std::min(h - 1, int(j) + reach); ++row) {
        if (spans_[std::size_t(row)][0] >= spans_[std::size_t(row)][1]) continue;
        a = std::min(a, spans_[std::size_t(row)][0]);
        b = std::max(b, spans_[std::size_t(row)][1]);
      }
      blurred_spans_[j] = {a, b};  // none: from w to 0
      for (int k = -reach; k <= reach; ++k) {
        const int row = int(j) + k;
        if (row < 0 || row >= h) continue;
        const float wk = weights[std::size_t(k + reach)];
        const float* in = scratch_.data() + std::size_t(row) * std::size_t(w);
        for (int i = a; i < b; ++i) out[i] += wk * in[i];
      }
    }
  }, "water blur (columns)");
}

void WaterLayer::upsample(int x0, int y0, int pw, int ph) {
  pixel_field_.resize(std::size_t(pw) * std::size_t(ph));
  // Each pixel column's two field columns and weight, once for all rows;
  // past the field's edge the edge repeats.
  std::vector<int> left(std::size_t(pw), 0), right(std::size_t(pw), 0);
  std::vector<float> weight(std::size_t(pw), 0.0f);
  const auto split = [&](int pixel, int cells, int& lo, int& hi, float& f) {  // pixel: from the field's corner
    const float u = (float(pixel) + 0.5f) / float(cell_) - 0.5f;
    const int i = int(std::floor(u));
    f = u - float(i);
    lo = std::clamp(i, 0, cells - 1);
    hi = std::clamp(i + 1, 0, cells - 1);
  };
  for (int x = 0; x < pw; ++x)
    split(x0 - x0_ + x, field_w_, left[std::size_t(x)], right[std::size_t(x)], weight[std::size_t(x)]);
  parallel::for_range(0, std::size_t(ph), kRowGrain, [&](std::size_t begin, std::size_t end) {
    for (std::size_t y = begin; y < end; ++y) {
      int j0 = 0, j1 = 0;
      float fy = 0.0f;
      split(y0 - y0_ + int(y), field_h_, j0, j1, fy);
      const float* top = field_.data() + std::size_t(j0) * std::size_t(field_w_);
      const float* bottom = field_.data() + std::size_t(j1) * std::size_t(field_w_);
      float* out = pixel_field_.data() + y * std::size_t(pw);
      for (std::size_t x = 0; x < std::size_t(pw); ++x) {
        const float fx = weight[x];
        const float upper = top[left[x]] + (top[right[x]] - top[left[x]]) * fx;
        const float lower = bottom[left[x]] + (bottom[right[x]] - bottom[left[x]]) * fx;
        out[x] = upper + (lower - upper) * fy;
      }
    }
  }, "water upsample");
}

void WaterLayer::shade(PixelBuffer target) {
  if (field_.empty()) return;
  // The pixels of the picture the field covers: [sx0, sx0 + pw) x [sy0, sy0 + ph).
  const int sx0 = std::max(0, x0_), sy0 = std::max(0, y0_);
  const int pw = std::min(target.width, x0_ + field_w_ * cell_) - sx0;
  const int ph = std::min(target.height, y0_ + field_h_ * cell_) - sy0;
  if (pw <= 0 || ph <= 0) return;
  // The thickness at each of those pixels' centres: the field itself, or
  // bilinear from the coarser field.
  const float* thickness = field_.data() + std::size_t(sy0 - y0_) * std::size_t(field_w_) + std::size_t(sx0 - x0_);
  int stride = field_w_;
  if (cell_ > 1) {
    upsample(sx0, sy0, pw, ph);
    thickness = pixel_field_.data();
    stride = pw;
  }
  const WaterStyle& s = style_;
  // Deeper inside than this, a pixel is all water and no line.
  const float interior = s.surface_width + 0.5f;
  parallel::for_range(0, std::size_t(ph), kRowGrain, [&](std::size_t begin, std::size_t end) {
    // The water over a background at a tint, the line and the coverage.
    const auto shade_pixel = [&](std::uint32_t pixel, const Tint& tint, float line, float coverage) {
      std::uint32_t out = pixel & 0xff000000u;  // alpha stays
      for (int c = 0; c < 3; ++c) {
        const float background = float((pixel >> (8 * c)) & 0xffu);
        const float water =
            background * tint.transmit[c] * (1.0f - tint.scatter) + s.deep_colour[std::size_t(c)] * tint.scatter;
        const float lit = water + (s.surface_colour[std::size_t(c)] - water) * line;
        out |= std::uint32_t(to_byte(background + (lit - background) * coverage)) << (8 * c);
      }
      return out;
    };
    // Neighbours past the picture repeat its edge: where the picture cuts
    // the water off, no surface line runs along the picture's edge.
    const auto row_of = [&](int y) { return thickness + std::size_t(std::clamp(y, 0, ph - 1)) * std::size_t(stride); };
    for (std::size_t yy = begin; yy < end; ++yy) {
      const int y = int(yy);
      const float *above = row_of(y - 1), *here = row_of(y), *below = row_of(y + 1);
      std::uint32_t* row = target.pixels + std::size_t(sy0 + y) * std::size_t(target.pitch) + std::size_t(sx0);
      // Only where the blurred field holds liquid (the pixel's two field
      // rows, a column either side for the interpolation).
      const int j = std::clamp(int(std::floor((float(sy0 - y0_ + y) + 0.5f) / float(cell_) - 0.5f)), 0, field_h_ - 1);
      const auto& top = blurred_spans_[std::size_t(j)];
      const auto& bottom = blurred_spans_[std::size_t(std::min(j + 1, field_h_ - 1))];
      const int from = std::max(0, (std::min(top[0], bottom[0]) - 1) * cell_ + x0_ - sx0);
      const int to = std::min(pw, (std::max(top[1], bottom[1]) + 1) * cell_ + x0_ - sx0);
      // Inside, neighbours mostly share the background and the tint's step:
      // the last one's colour is reused.
      std::uint32_t last_background = 0, last_out = 0;
      std::size_t last_step = tint_.size();
      for (int x = from; x < to; ++x) {
        const float t = here[x];
        if (t < 0.1f * s.threshold) continue;  // far outside: not even the edge's anti-aliasing reaches here
        const float gx = 0.5f * (here[std::min(x + 1, pw - 1)] - here[std::max(x - 1, 0)]);
        const float gy = 0.5f * (below[x] - above[x]);
        const float slope2 = gx * gx + gy * gy, excess = t - s.threshold;
        const std::size_t step = std::min(tint_.size() - 1, std::size_t(t * kTableStepsPerLayer + 0.5f));
        const std::uint32_t pixel = row[x];
        if (excess > 0.0f && excess * excess >= interior * interior * slope2) {
          if (pixel != last_background || step != last_step) {
            last_background = pixel;
            last_step = step;
            last_out = shade_pixel(pixel, tint_[step], 0.0f, 1.0f);
          }
          row[x] = last_out;
          continue;
        }
        // Near the surface: the signed distance to it in pixels (positive
        // inside), from the field's slope, anti-aliases the edge and places
        // the line.
        const float inside = excess / std::max(std::sqrt(slope2), 1e-4f);
        const float coverage = std::clamp(inside + 0.5f, 0.0f, 1.0f);
        if (coverage <= 0.0f) continue;
        const float line = s.surface_width > 0.0f ? std::clamp(s.surface_width + 0.5f - inside, 0.0f, 1.0f) : 0.0f;
        row[x] = shade_pixel(pixel, tint_[step], line, coverage);
      }
    }
  }, "water shade");
}

double WaterLayer::total() const {
  double sum = 0.0;
  for (const float t : field_) sum += double(t);
  return sum * double(cell_ * cell_);
}

}  // namespace hetsim::demo
