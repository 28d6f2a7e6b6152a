#include "scheduler/step_common.h"

#include <algorithm>
#include <cstdio>

namespace hetsim {

unsigned int integrate_large(const LargeState& current, const std::vector<hs_float2>& force,
                             const PhysicsParams& physics, LargeState& next) {
  unsigned int failure = HS_NO_FAILURE;
  next.position = current.position;
  next.velocity = current.velocity;
  next.radius = current.radius;
  for (std::size_t i = 0; i < current.position.size(); ++i) {
    const int code = hs_integrate(&next.position[i], &next.velocity[i], force[i],
                                  physics.large_inv_mass[i], physics.gravity, physics.dt,
                                  current.radius[i]);
    if (code != HS_STEP_OK) failure = std::min(failure, hs_failure(unsigned(i), code));
  }
  return failure;
}

unsigned int integrate_small_host(const SmallState& current, const std::vector<hs_float2>& force,
                                  const std::vector<hs_float2>& external_force,
                                  const PhysicsParams& physics, SmallState& next) {
  unsigned int failure = HS_NO_FAILURE;
  next.position = current.position;
  next.velocity = current.velocity;
  next.id = current.id;
  for (std::size_t i = 0; i < current.position.size(); ++i) {
    const int code = hs_integrate(&next.position[i], &next.velocity[i], force[i] + external_force[i],
                                  physics.small_inv_mass, physics.gravity, physics.dt,
                                  physics.small_radius);
    if (code != HS_STEP_OK) failure = std::min(failure, hs_failure(unsigned(current.id[i]), code));
  }
  return failure;
}

void throw_if_blown_up(long long step, unsigned int small_failure, unsigned int large_failure,
                       const SmallState& small_next, const LargeState& large_next,
                       const PhysicsParams& physics) {
  if (small_failure == HS_NO_FAILURE && large_failure == HS_NO_FAILURE) return;
  char hint[256];
  std::snprintf(hint, sizeof hint,
                "Hint: dt = %g s (stability limit %g s), stiffness = %g N/m; lower dt, lower "
                "initial speeds, or remove initial overlaps.",
                double(physics.dt), double(physics.dt_limit), double(physics.stiffness));
  const bool small = small_failure != HS_NO_FAILURE;
  const unsigned int failure = small ? small_failure : large_failure;
  const int id = hs_failure_id(failure);
  const int code = hs_failure_code(failure);
  if (small) {  // small failures carry the id; find its slot
    const std::size_t slot = std::size_t(std::find(small_next.id.begin(), small_next.id.end(), id) - small_next.id.begin());
    throw BlowUpError(step, Group::small, id, code, small_next.position[slot], small_next.velocity[slot], hint);
  }
  throw BlowUpError(step, Group::large, id, code, large_next.position[std::size_t(id)],
                    large_next.velocity[std::size_t(id)], hint);
}

void count_large_outside(const LargeState& large, const hs_grid& domain_grid,
                         const std::array<float, 2>& domain_max, OutsideReport& report) {
  report.large_count = 0;
  report.first_large_id = -1;
  for (std::size_t i = 0; i < large.position.size(); ++i) {
    const hs_float2 p = large.position[i];
    const bool inside = p.x >= domain_grid.origin_x && p.x <= domain_max[0] &&
                        p.y >= domain_grid.origin_y && p.y <= domain_max[1];
    if (!inside && report.large_count++ == 0) report.first_large_id = int(i);
  }
}

}  // namespace hetsim
