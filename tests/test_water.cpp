// The wave machine's water layer (demos/water_renderer.h): blocks of
// particles at the fluid's spacing drawn into a small picture, at the scale
// of the wave machine (particles under a pixel) and zoomed in (particles of
// several pixels, a coarser field).
#include <gtest/gtest.h>

#include <cstdint>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "demos/water_renderer.h"
#include "scheduler/parallel.h"

namespace hetsim::demo {
namespace {

constexpr std::uint32_t kBackground = 0xfff7fafau;  // the renderer's, R G B A = fa fa f7 ff
constexpr int kWidth = 200, kHeight = 150;

struct Rgb {
  int r, g, b;
  int sum() const { return r + g + b; }
};
Rgb rgb(std::uint32_t c) { return {int(c & 0xff), int((c >> 8) & 0xff), int((c >> 16) & 0xff)}; }

// World x and y in pixels times 1/scale: pixel (x, y) is world (x, h - y) / scale.
View pixel_view(float scale) { return View(scale, 0.5f * kWidth / scale, 0.5f * kHeight / scale, kWidth, kHeight); }

// A block of particles of radius `radius_px` at spacing 2 radii, covering
// pixels [x0, x1) x [y0, y1) (y down); with `jitter`, each moved up to that
// many spacings off the lattice, as in a liquid.
void add_block(std::vector<ParticleRecord>& out, float scale, float radius_px, float x0, float y0, float x1, float y1,
               float jitter = 0.0f) {
  const float spacing = 2.0f * radius_px;
  std::mt19937 random(7);  // its raw output is fixed by the standard, unlike the distributions'
  const auto offset = [&] { return jitter * spacing * (2.0f * float(random()) / float(std::mt19937::max()) - 1.0f); };
  for (float y = y0 + 0.5f * spacing; y < y1; y += spacing)
    for (float x = x0 + 0.5f * spacing; x < x1; x += spacing) {
      const float px = x + offset(), py = y + offset();
      out.push_back({Group::small, int(out.size()), px / scale, (float(kHeight) - py) / scale, 0.0f, 0.0f, radius_px / scale});
    }
}

struct Picture {
  std::vector<std::uint32_t> pixels = std::vector<std::uint32_t>(std::size_t(kWidth) * kHeight, kBackground);
  PixelBuffer buffer() { return {pixels.data(), kWidth, kWidth, kHeight}; }
  std::uint32_t at(int x, int y) const { return pixels[std::size_t(y) * kWidth + std::size_t(x)]; }
};

Picture draw(const std::vector<ParticleRecord>& particles, float scale, WaterStyle style = {}) {
  Picture picture;
  WaterLayer water(style);
  water.draw(particles, pixel_view(scale), picture.buffer());
  return picture;
}

// The wave machine's 0.58 px radius at 1280x720, and a zoomed-in 4 px.
class WaterAtScale : public ::testing::TestWithParam<float> {};
constexpr float kScale = 100.0f;  // px a metre; the radius sets the zoom

// The most R + G + B may vary inside the liquid (of some 390): under 4%,
// no grain to see.
constexpr int kGrain = 15;

TEST_P(WaterAtScale, ABlockIsWaterInsideBackgroundOutsideAndLinedBrightAtItsEdge) {
  const float radius_px = GetParam();
  std::vector<ParticleRecord> particles;
  add_block(particles, kScale, radius_px, 40.0f, 50.0f, 160.0f, 130.0f, 0.1f);
  const Picture picture = draw(particles, kScale);

  // Inside: tinted, blue kept most and red least (Beer-Lambert, red absorbed first).
  const Rgb inside = rgb(picture.at(100, 100));
  EXPECT_LT(inside.r + 60, inside.b) << "inside " << inside.r << " " << inside.g << " " << inside.b;
  EXPECT_LT(inside.r, inside.g);
  EXPECT_LT(inside.g, inside.b);
  // The interior, 3 blur sigmas (1.6 radii) in from the edges, is even: no particle grain.
  for (int y = 70; y < 110; y += 3)
    for (int x = 60; x < 140; x += 3)
      EXPECT_LE(std::abs(rgb(picture.at(x, y)).sum() - inside.sum()), kGrain) << "grain at " << x << "," << y;
  // Outside, a few pixels off the block: the background, exactly.
  const int reach = 8;
  for (int x = 0; x < kWidth; ++x) {
    EXPECT_EQ(picture.at(x, 50 - reach), kBackground) << "above the block, x " << x;
    EXPECT_EQ(picture.at(x, 130 + reach), kBackground) << "below the block, x " << x;
  }
  for (int y = 0; y < kHeight; ++y) EXPECT_EQ(picture.at(40 - reach, y), kBackground) << "left of the block, y " << y;

  // The top surface: each column down from the background meets, within a
  // few pixels of the block's edge, a line brighter than the interior, and
  // brighter than the same edge drawn without a line (whose anti-aliasing
  // and thin water are light too), then the interior.
  WaterStyle unlined;
  unlined.surface_width = 0.0f;
  const Picture plain = draw(particles, kScale, unlined);
  const int depth = int(3.0f * std::max(1.0f, 1.6f * radius_px)) + 4;  // past the blur's reach
  for (int x = 60; x < 140; ++x) {
    int first = 30;
    while (first < 70 && picture.at(x, first) == kBackground) ++first;
    ASSERT_GE(first, 50 - 4) << "column " << x;
    ASSERT_LE(first, 50 + 4) << "column " << x;
    int brightest = 0, lined_sum = 0, plain_sum = 0;
    for (int y = first; y < first + 3; ++y) {
      brightest = std::max(brightest, rgb(picture.at(x, y)).sum());
      lined_sum += rgb(picture.at(x, y)).sum();
      plain_sum += rgb(plain.at(x, y)).sum();
    }
    EXPECT_GT(brightest, inside.sum() + 90) << "no bright surface line in column " << x;
    EXPECT_GT(lined_sum, plain_sum + 100) << "the line does not brighten the edge in column " << x;
    EXPECT_LE(std::abs(rgb(picture.at(x, first + depth)).sum() - inside.sum()), kGrain) << "column " << x;
  }
}

TEST_P(WaterAtScale, WaterThePictureCutsOffStaysEvenToTheEdge) {
  const float radius_px = GetParam();
  std::vector<ParticleRecord> particles;
  add_block(particles, kScale, radius_px, -60.0f, 50.0f, 100.0f, 130.0f, 0.1f);  // past the left edge
  const Picture picture = draw(particles, kScale);
  const Rgb inside = rgb(picture.at(60, 100));
  EXPECT_LT(inside.r + 60, inside.b);
  // No fading towards the edge and no surface line along it.
  for (int y = 70; y < 110; ++y)
    for (int x = 0; x < 3; ++x)
      EXPECT_LE(std::abs(rgb(picture.at(x, y)).sum() - inside.sum()), kGrain) << "at " << x << "," << y;
}

TEST_P(WaterAtScale, ThickerWaterIsDarkerAndMoreTinted) {
  const float radius_px = GetParam();
  std::vector<ParticleRecord> particles;
  std::vector<Rgb> seen;
  for (int layers = 1; layers <= 3; ++layers) {
    add_block(particles, kScale, radius_px, 40.0f, 50.0f, 160.0f, 130.0f);  // another layer over the same block
    seen.push_back(rgb(draw(particles, kScale).at(100, 100)));
  }
  for (std::size_t k = 1; k < seen.size(); ++k) {
    EXPECT_LT(seen[k].sum() + 30, seen[k - 1].sum()) << k + 1 << " layers are not darker than " << k;
    EXPECT_LT(seen[k].r, seen[k - 1].r) << "red, " << k + 1 << " layers";
    // More tinted: blue's lead over red grows relative to the brightness.
    EXPECT_GT(float(seen[k].b - seen[k].r) / float(seen[k].sum()), float(seen[k - 1].b - seen[k - 1].r) / float(seen[k - 1].sum()))
        << k + 1 << " layers";
  }
}

TEST_P(WaterAtScale, TheBlurKeepsTheTotalAndSmoothsTheGrain) {
  const float radius_px = GetParam();
  std::vector<ParticleRecord> particles;
  add_block(particles, kScale, radius_px, 40.0f, 50.0f, 160.0f, 130.0f, 0.15f);
  WaterLayer water;
  water.splat(particles, pixel_view(kScale), kWidth, kHeight);
  const float spacing_px = 2.0f * radius_px;
  const double expected = double(particles.size()) * double(spacing_px * spacing_px);
  const double splatted = water.total();
  EXPECT_NEAR(splatted, expected, 1e-4 * expected) << "the splat lost or made liquid";
  // The standard deviation of the block's interior, before and after.
  const auto interior_spread = [&] {
    const int cell = water.cell_pixels();
    double sum = 0.0, sum2 = 0.0;
    int n = 0;
    for (int y = 70; y < 110; ++y)
      for (int x = 60; x < 140; ++x) {
        const int i = (x - water.field_x0()) / cell, j = (y - water.field_y0()) / cell;
        const double t = water.thickness()[std::size_t(j) * std::size_t(water.field_width()) + std::size_t(i)];
        sum += t;
        sum2 += t * t;
        ++n;
      }
    return std::sqrt(std::max(0.0, sum2 / n - (sum / n) * (sum / n)));
  };
  const double before = interior_spread();
  water.blur();
  EXPECT_NEAR(water.total(), splatted, 1e-4 * splatted) << "the blur lost or made liquid";
  const double after = interior_spread();
  EXPECT_LT(after, 0.05) << "the interior is not even after the blur";
  EXPECT_LT(after, 0.7 * before) << "the blur did not smooth the grain";
  std::printf("interior spread %.4f before the blur, %.4f after\n", before, after);
}

INSTANTIATE_TEST_SUITE_P(Radius, WaterAtScale, ::testing::Values(0.58f, 4.0f));

TEST(Water, NoSmallParticlesInViewLeaveThePictureUntouched) {
  const Picture untouched;
  EXPECT_EQ(draw({}, kScale).pixels, untouched.pixels) << "no particles";
  std::vector<ParticleRecord> large{{Group::large, 0, 1.0f, 0.7f, 0.0f, 0.0f, 0.05f}};
  EXPECT_EQ(draw(large, kScale).pixels, untouched.pixels) << "only large particles";
  std::vector<ParticleRecord> away;
  add_block(away, kScale, 1.0f, 400.0f, 400.0f, 450.0f, 450.0f);  // far right of and below the picture
  EXPECT_EQ(draw(away, kScale).pixels, untouched.pixels) << "only particles outside the picture";
}

TEST(Water, OnePictureWhateverTheThreadCount) {
  std::vector<ParticleRecord> particles;
  add_block(particles, kScale, 0.58f, 40.0f, 50.0f, 160.0f, 130.0f);
  add_block(particles, kScale, 0.58f, 20.3f, 10.7f, 70.1f, 60.9f);  // overlapping, off the lattice
  std::vector<std::vector<std::uint32_t>> pictures;
  for (int threads : {1, 2, 0}) {  // 0: all cores
    parallel::WorkerPool pool(threads);
    pool.execute([&] { pictures.push_back(draw(particles, kScale).pixels); });
  }
  EXPECT_EQ(pictures[0], pictures[1]);
  EXPECT_EQ(pictures[0], pictures[2]);
}

}  // namespace
}  // namespace hetsim::demo
