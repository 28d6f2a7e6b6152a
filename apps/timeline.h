// The paper's Fig. 4 for traced runs: per run a block of rows, one per
// thread and one for the device queue, over a window from the middle of the
// run, stacked on one time axis, as SVG (apps/svg_to_png.h makes the PNG).
#pragma once

#include <string>
#include <vector>

#include "apps/profile_summary.h"
#include "apps/traced_run.h"

namespace hetsim {

// The window's width in ms: what `hetsim profile --window-ms` takes at most,
// and the narrowest drawn (a fitted window of steps too short to time).
inline constexpr double kMaxWindowMs = 10000.0, kMinWindowMs = 0.001;

// window_ms <= 0: two of the slowest run's median steps. Clamped to
// [kMinWindowMs, kMaxWindowMs]; at most 11 ticks on the axis.
std::string timeline_svg(const std::vector<TracedRun>& runs, const std::vector<ProfileSummary>& summaries,
                         double window_ms);

}  // namespace hetsim
