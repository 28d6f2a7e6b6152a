// SVG text to a PNG file, drawn by librsvg on a cairo surface at the SVG's
// own width and height (what the profiler's timeline and the benchmark
// suite's plot are written with).
#pragma once

#include <string>

#include "apps/output_file.h"

namespace hetsim {

// Throws Error naming out's path if the SVG does not parse or has no size in
// pixels, or if a write fails. Writes to `out`, does not commit it.
void write_svg_as_png(const std::string& svg, OutputFile& out);

// The same, to a new file written whole or not at all (apps/output_file.h).
void svg_to_png(const std::string& svg, const std::string& png_path);

}  // namespace hetsim
