// What one step's phases cost: wall-clock milliseconds per phase, filled by
// every execution mode and read by the CLI's --report and the demo's panel.
#pragma once

#include <chrono>
#include <vector>

#include "host/trace.h"

namespace hetsim {

// Wall-clock milliseconds of each named phase of the last step.
struct StepProfile {
  struct Phase {
    const char* name;
    double ms;
  };
  std::vector<Phase> phases;
  void clear() { phases.clear(); }
};

// Times a phase into the profile when it goes out of scope, and records it
// as a span when tracing is on.
class PhaseTimer {
 public:
  PhaseTimer(StepProfile& profile, const char* name, SpanKind kind = SpanKind::cpu)
      : profile_(profile), name_(name), kind_(kind), start_(std::chrono::steady_clock::now()) {}
  ~PhaseTimer() {
    const auto end = std::chrono::steady_clock::now();
    profile_.phases.push_back({name_, std::chrono::duration<double, std::milli>(end - start_).count()});
    if (Trace::instance().enabled()) {
      auto ns = [](std::chrono::steady_clock::time_point t) {
        return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
      };
      Trace::instance().record(name_, kind_, ns(start_), ns(end));
    }
  }
  PhaseTimer(const PhaseTimer&) = delete;
  PhaseTimer& operator=(const PhaseTimer&) = delete;

 private:
  StepProfile& profile_;
  const char* name_;
  SpanKind kind_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace hetsim
