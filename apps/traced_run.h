// One traced run of a scene: what `hetsim profile` records per mode and what
// its summary, its Chrome trace and its timeline are made from.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "host/trace.h"

namespace hetsim {

// The name of the span the profiler wraps around each traced step.
inline constexpr const char* kStepSpan = "step";

struct TracedRun {
  std::string label;
  std::string description;
  std::vector<std::string> tracks;
  std::vector<Span> spans;
  double untraced_step_ms = 0.0;  // median of steps with tracing off...
  double traced_step_ms = 0.0;    // ...and on, alternating blocks on the same simulation
  double ns_per_span = 0.0;       // measured cost of recording one span
};

inline double ns_to_ms(std::int64_t ns) { return double(ns) * 1e-6; }

}  // namespace hetsim
