// The liquid drawn as water: the screen-space fluid rendering of the
// reference's SSFR pipeline (../shared/reference/002_...), in 2D. The small
// particles are splatted into a thickness field, the field is smoothed with
// a separable Gaussian, thresholded to a surface and shaded by thickness
// with a Beer-Lambert tint, with a bright line along the surface.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "demos/view.h"
#include "hetsim/simulation.h"

namespace hetsim::demo {

// A frame's pixels: 32 bits each, bytes R, G, B, A in memory (0xAABBGGRR
// read as a little-endian uint32), `pitch` pixels from one row to the next.
struct PixelBuffer {
  std::uint32_t* pixels;
  int pitch, width, height;
};

// The look. Thickness is in rest layers: a block of liquid at the fluid's
// spacing (two particle radii) is 1 deep everywhere inside.
struct WaterStyle {
  float threshold = 0.5f;                       // thickness at the surface: half a layer, where a block's mass ends
  std::array<float, 3> absorption{1.3f, 0.55f, 0.16f};  // Beer-Lambert sigma per layer, R G B: red goes first
  std::array<float, 3> deep_colour{10.0f, 45.0f, 95.0f};  // what the light scattered inside tends to
  float scattering = 0.12f;                     // per layer, towards deep_colour
  std::array<float, 3> surface_colour{175.0f, 230.0f, 255.0f};
  float surface_width = 2.0f;                   // px; 0: no line
  float splat_radii = 2.0f;                     // the splat's reach, in particle radii (at least 2.5 px)
  float blur_spacings = 0.8f;                   // the Gaussian's sigma, in particle spacings (at least 1 px)
};

class WaterLayer {
 public:
  explicit WaterLayer(WaterStyle style = {});

  // Draws the small particles of `particles` as water over what `target`
  // holds (splat, blur, shade). Without small particles in view the target
  // is untouched.
  void draw(const std::vector<ParticleRecord>& particles, const View& view, PixelBuffer target);

  // draw()'s passes, public for the tests.
  // The thickness field over the particles' pixel box, each particle's
  // footprint adding up to exactly its share (spacing^2 in pixels).
  void splat(const std::vector<ParticleRecord>& particles, const View& view, int width, int height);
  // The separable Gaussian (its weights sum to 1, so the total stays).
  void blur();
  // Threshold and shade into `target` (the field upsampled to pixels first
  // where the field is coarser than them).
  void shade(PixelBuffer target);

  // The field: field_width() x field_height() cells of cell_pixels() square
  // pixels, its corner at pixel (field_x0(), field_y0()), reaching past the
  // picture where the liquid does; empty where no small particle is in view.
  const std::vector<float>& thickness() const { return field_; }
  int field_width() const { return field_w_; }
  int field_height() const { return field_h_; }
  int field_x0() const { return x0_; }
  int field_y0() const { return y0_; }
  int cell_pixels() const { return cell_; }
  // The field's integral in pixel^2 layers (the particles' spacing^2 summed).
  double total() const;

 private:
  // The field, bilinear, at the centres of the pixels [x0, x0 + pw) x [y0, y0 + ph).
  void upsample(int x0, int y0, int pw, int ph);

  // The tint by thickness, tabled (water_renderer.cpp).
  struct Tint {
    float transmit[3];  // exp(-absorption_c T), R G B
    float scatter;      // 1 - exp(-scattering T)
  };
  WaterStyle style_;
  std::vector<Tint> tint_;
  std::vector<float> field_, scratch_, pixel_field_;
  // A row's cells [from, to) that hold liquid, spread by the blur's rows
  // pass, and by both passes: the passes skip the rest.
  std::vector<std::array<int, 2>> spans_, blurred_spans_;
  std::vector<std::array<float, 2>> centres_;  // the splat's, in pixels, then cells
  std::vector<std::uint32_t> band_start_, band_members_;  // the centres reaching each band of rows
  int field_w_ = 0, field_h_ = 0, x0_ = 0, y0_ = 0, cell_ = 1;
  float sigma_cells_ = 1.0f;
};

}  // namespace hetsim::demo
