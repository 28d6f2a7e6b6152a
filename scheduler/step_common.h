// Pieces every execution mode shares: large-particle integration, the
// blow-up check and the domain check of large particles.
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>

#include "host/cl_runtime.h"
#include "host/physics.h"
#include "host/step_profile.h"
#include "host/state.h"
#include "host/step_types.h"

namespace hetsim {

// The one host integration of each group (the kernels are the device's):
// slots [lo, hi) from `current` into `next`, which is sized already. Returns
// min(hs_failure(id, code)) over failing particles, or HS_NO_FAILURE: the
// encoding the kernels use (a large particle's index is its id; small
// particles report their id, not their slot).
inline unsigned int integrate_large_range(const LargeState& current, const Loads& load, const PhysicsParams& physics,
                                          LargeState& next, std::size_t lo, std::size_t hi) {
  unsigned int failure = HS_NO_FAILURE;
  for (std::size_t i = lo; i != hi; ++i) {
    next.position[i] = current.position[i];
    next.velocity[i] = current.velocity[i];
    next.angle[i] = current.angle[i];
    next.angular_velocity[i] = current.angular_velocity[i];
    int code = hs_integrate(&next.position[i], &next.velocity[i], load.force[i], physics.large_inv_mass[i],
                            physics.gravity, physics.dt, current.radius[i]);
    const int spin = hs_integrate_rotation(&next.angle[i], &next.angular_velocity[i], load.torque[i],
                                           physics.large_inv_inertia[i], physics.dt);
    if (code == HS_STEP_OK) code = spin;
    if (code != HS_STEP_OK) failure = std::min(failure, hs_failure(unsigned(i), code));
  }
  return failure;
}

// The small particles' arrays as plain pointers, so the loop keeps them in
// registers (the stores could otherwise alias the vectors' own pointers).
// large_small_load: the reactions of the large particles, added to
// small_load's; null where small_load holds them already
// (LargeParallel::merge_into), when +0 is added instead, as to a particle
// that no large one touches: the same bits.
struct SmallIntegration {
  SmallIntegration(const SmallState& current, const Loads& small_load, const Loads* large_small_load,
                   const PhysicsParams& physics, SmallState& next)
      : position(current.position.data()),
        velocity(current.velocity.data()),
        angle(current.angle.data()),
        angular_velocity(current.angular_velocity.data()),
        id(current.id.data()),
        force(small_load.force.data()),
        external_force(large_small_load ? large_small_load->force.data() : nullptr),
        torque(small_load.torque.data()),
        external_torque(large_small_load ? large_small_load->torque.data() : nullptr),
        next_position(next.position.data()),
        next_velocity(next.velocity.data()),
        next_angle(next.angle.data()),
        next_angular_velocity(next.angular_velocity.data()),
        next_id(next.id.data()),
        inv_mass(physics.small_inv_mass),
        inv_inertia(physics.small_inv_inertia),
        dt(physics.dt),
        radius(physics.small_radius),
        gravity(physics.gravity),
        stream(current.position.size() >= kStreamFrom) {}
  const hs_float2 *position, *velocity;
  const float *angle, *angular_velocity;
  const std::int32_t* id;
  const hs_float2 *force, *external_force;  // external_*: null where the loads hold the reactions
  const float *torque, *external_torque;
  hs_float2 *next_position, *next_velocity;
  float *next_angle, *next_angular_velocity;
  std::int32_t* next_id;  // null: next holds current's ids already, and none is copied
  float inv_mass, inv_inertia, dt, radius;
  hs_float2 gravity;
  // From this many particles the step's arrays (about 400 bytes a particle,
  // the two contact tables 240 of them) are many times any last-level
  // cache, and what the integration writes but the positions is read back
  // from memory next step anyway: it is written past the caches, without
  // the reads of its lines a store would cost (docs/performance.md, "The
  // empty particles' own loop, streaming stores and the large-small
  // prefetch").
  static constexpr std::size_t kStreamFrom = std::size_t(1) << 18;
  bool stream;

  // Compiled on its own: inlined into the owned chunks' scheduling, the loop
  // ran 15 % slower on one thread (docs/performance.md, "Owned chunks").
  // Four particles at a time where SSE2 is there, with the same float
  // operations lane by lane as one at a time.
  __attribute__((noinline)) unsigned int run(std::size_t lo, std::size_t hi) const;
  template <bool kStream, bool kExternal>
  unsigned int run_four_wide(std::size_t lo, std::size_t hi) const;
  // hs_integrate and hs_integrate_rotation, one particle at a time: the
  // reference's integration, the four-wide loop's tail, and where that loop
  // met a failure, the failure's code.
  unsigned int run_one_at_a_time(std::size_t lo, std::size_t hi) const;
};

// Sizes `next` like `current` (what the integrations above expect).
void size_like(const SmallState& current, SmallState& next);
void size_like(const LargeState& current, LargeState& next);

// Serially, every particle (the reference).
unsigned int integrate_large(const LargeState& current, const Loads& load, const PhysicsParams& physics,
                             LargeState& next);
unsigned int integrate_small_host(const SmallState& current, const Loads& load, const Loads& external,
                                  const PhysicsParams& physics, SmallState& next);

// Adds each device command's time (LaunchLog, after the step) to its phase;
// a command of no phase (a copy between host and device) counts only in the
// whole step.
void add_device_timings(const std::vector<LaunchLog::Timing>& timings, StepProfile& profile);

// Throws BlowUpError for the first failure: small particles before large.
// `small_next`/`large_next` hold the values that failed.
void throw_if_blown_up(long long step, unsigned int small_failure, unsigned int large_failure,
                       const SmallState& small_next, const LargeState& large_next,
                       const PhysicsParams& physics);

// Counts large particles whose centre left the domain.
void count_large_outside(const LargeState& large, const hs_grid& domain_grid,
                         const std::array<float, 2>& domain_max, OutsideReport& report);

}  // namespace hetsim
