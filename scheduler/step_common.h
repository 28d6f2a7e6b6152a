// Pieces every execution mode shares: large-particle integration, the
// blow-up check and the domain check of large particles.
#pragma once

#include <span>

#include "host/physics.h"
#include "host/state.h"
#include "host/step_types.h"

namespace hetsim {

// Integrates large particles from `current` into `next` (positions and
// velocities only). Returns min(hs_failure(index, code)) over failing particles, or
// HS_NO_FAILURE: the encoding the kernels use (a large particle's index is its
// id; small particles report their id, not their slot).
unsigned int integrate_large(const LargeState& current, const std::vector<hs_float2>& force,
                             const PhysicsParams& physics, LargeState& next);

// Integrates small particles on the host (reference and CPU paths).
unsigned int integrate_small_host(const SmallState& current, const std::vector<hs_float2>& force,
                                  const std::vector<hs_float2>& external_force,
                                  const PhysicsParams& physics, SmallState& next);

// Throws BlowUpError for the first failure: small particles before large.
// `small_next`/`large_next` hold the values that failed.
void throw_if_blown_up(long long step, unsigned int small_failure, unsigned int large_failure,
                       const SmallState& small_next, const LargeState& large_next,
                       const PhysicsParams& physics);

// Counts large particles whose centre left the domain.
void count_large_outside(const LargeState& large, const hs_grid& domain_grid,
                         const std::array<float, 2>& domain_max, OutsideReport& report);

}  // namespace hetsim
