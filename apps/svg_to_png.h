// SVG text to a PNG file, drawn by librsvg on a cairo surface at the SVG's
// own width and height (what the profiler's timeline and the benchmark
// suite's plot are written with).
#pragma once

#include <string>

namespace hetsim {

// Throws Error naming png_path if the SVG does not parse or has no size in
// pixels, or if the file cannot be written.
void svg_to_png(const std::string& svg, const std::string& png_path);

}  // namespace hetsim
