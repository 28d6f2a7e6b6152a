// The wave machine's world-to-pixel mapping, shared by the drawing, the
// water layer and the controls (the mouse).
#pragma once

#include <algorithm>

#include "hetsim/simulation.h"

namespace hetsim::demo {

// World-to-pixel mapping: `scale` pixels a metre, the world point (cx, cy)
// at the picture's centre, y up in the world and down in the picture.
struct View {
  float scale, cx, cy, width, height;
  // The scene's domain fitted into a w x h picture: the domain's width
  // against the picture's width, two thirds of its height (the tank's reach,
  // not the whole square domain: the wave machines' tank tilted 15 degrees
  // spans 4.45 of the domain's 7 m) in height.
  View(const Scene& scene, int w, int h)
      : scale(std::min(float(w) / (scene.domain_max[0] - scene.domain_min[0]),
                       float(h) / ((scene.domain_max[1] - scene.domain_min[1]) * 0.66f))),
        cx(0.5f * (scene.domain_min[0] + scene.domain_max[0])),
        cy(0.5f * (scene.domain_min[1] + scene.domain_max[1])),
        width(float(w)),
        height(float(h)) {}
  View(float pixels_per_metre, float centre_x, float centre_y, int w, int h)
      : scale(pixels_per_metre), cx(centre_x), cy(centre_y), width(float(w)), height(float(h)) {}
  float x(float wx) const { return 0.5f * width + (wx - cx) * scale; }
  float y(float wy) const { return 0.5f * height - (wy - cy) * scale; }
  float wx(float px) const { return (px - 0.5f * width) / scale + cx; }
  float wy(float py) const { return (0.5f * height - py) / scale + cy; }
};

}  // namespace hetsim::demo
