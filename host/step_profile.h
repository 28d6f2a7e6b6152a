// What one step's phases cost: a fixed set of phases, the same in every
// execution mode (as Box2D's b2Profile), so `--report` and the demo's panel
// compare modes slot by slot. A mode leaves a phase it does not have at 0.
// Phases may run concurrently (the hetero mode's device and pool, the cpu
// mode's parallel pairs), so they need not add up to the step.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>

#include "host/modes.h"
#include "host/trace.h"

namespace hetsim {

enum class Phase {
  step,              // the whole step, wall clock
  sort,              // Z-order sort of the small particles
  grid_build,        // small-particle grid
  large_large,       // large-large, large-wall and large-body forces
  sync_grid,         // sync 1: the pool waits for the grid
  small_collision,   // small-small, small-wall and small-body forces
  large_small,       // large-small forces
  merge,             // large-small reactions merged into the small particles' force
  integrate_small,
  integrate_large,
  body_reactions,    // waiting for the device's rigid-body reaction sums
  bodies,            // Box2D's step
  sync_integration,  // sync 2: waiting for the small integration
  fluid_density,     // the fluid's densities: PBF's constraints (lambda), every iteration; sph's rho, rho_near
  fluid_correction,  // the fluid's position corrections and walls, every iteration
  fluid_viscosity,   // the fluid's velocities from the corrected positions, and XSPH
  fluid_force,       // sph: pressure, near-pressure, walls and viscosity, and the symplectic Euler step
};
inline constexpr std::size_t kPhaseCount = std::size_t(Phase::fluid_force) + 1;

// Each phase's id (the --report key) and the label of its trace spans.
template <>
struct EnumNames<Phase> {
  static constexpr const char* what = "phase";
  static constexpr std::array table{
      std::pair{Phase::step, "step"},
      std::pair{Phase::sort, "sort"},
      std::pair{Phase::grid_build, "grid_build"},
      std::pair{Phase::large_large, "large_large"},
      std::pair{Phase::sync_grid, "sync_grid"},
      std::pair{Phase::small_collision, "small_collision"},
      std::pair{Phase::large_small, "large_small"},
      std::pair{Phase::merge, "merge"},
      std::pair{Phase::integrate_small, "integrate_small"},
      std::pair{Phase::integrate_large, "integrate_large"},
      std::pair{Phase::body_reactions, "body_reactions"},
      std::pair{Phase::bodies, "bodies"},
      std::pair{Phase::sync_integration, "sync_integration"},
      std::pair{Phase::fluid_density, "fluid_density"},
      std::pair{Phase::fluid_correction, "fluid_correction"},
      std::pair{Phase::fluid_viscosity, "fluid_viscosity"},
      std::pair{Phase::fluid_force, "fluid_force"}};
  static_assert(table.size() == kPhaseCount);
};
inline constexpr std::array<const char*, kPhaseCount> kPhaseLabels{
    "step",
    "Z-order sort",
    "grid build",
    "large-large collision",
    "sync 1: wait for the grid",
    "small collision",
    "large-small collision",
    "merge large-small forces",
    "integrate small",
    "integrate large",
    "wait for the device's body reactions",
    "rigid bodies: Box2D step",
    "sync 2: wait for the small integration",
    "fluid: densities (pbf: constraints)",
    "fluid: position corrections",
    "fluid: velocities and viscosity",
    "fluid: forces and integration (sph)"};
inline const char* phase_label(Phase phase) { return kPhaseLabels[std::size_t(phase)]; }

// Wall-clock milliseconds of each phase of the last step.
struct StepProfile {
  std::array<double, kPhaseCount> ms{};
  double& operator[](Phase phase) { return ms[std::size_t(phase)]; }
  double operator[](Phase phase) const { return ms[std::size_t(phase)]; }
  void clear() { ms.fill(0.0); }
};

// Adds a phase's wall time to the profile when it goes out of scope, and
// records it as a span when tracing is on (except the whole step, which the
// caller traces). Timers on different threads write different phases.
class PhaseTimer {
 public:
  PhaseTimer(StepProfile& profile, Phase phase, SpanKind kind = SpanKind::cpu)
      : profile_(profile), phase_(phase), kind_(kind), start_(std::chrono::steady_clock::now()) {}
  ~PhaseTimer() {
    const auto end = std::chrono::steady_clock::now();
    profile_[phase_] += std::chrono::duration<double, std::milli>(end - start_).count();
    if (phase_ != Phase::step && Trace::instance().enabled()) {
      auto ns = [](std::chrono::steady_clock::time_point t) {
        return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
      };
      Trace::instance().record(phase_label(phase_), kind_, ns(start_), ns(end));
    }
  }
  PhaseTimer(const PhaseTimer&) = delete;
  PhaseTimer& operator=(const PhaseTimer&) = delete;

 private:
  StepProfile& profile_;
  Phase phase_;
  SpanKind kind_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace hetsim
