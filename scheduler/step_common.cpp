#include "scheduler/step_common.h"

#include <algorithm>
#include <cstdio>
#include <string_view>
#include <utility>

namespace hetsim {
namespace {

// Where each device command's time goes in the step's profile. The large
// particles' one force kernel also takes their large-large and wall terms:
// it counts as large-small, the bulk of its work.
constexpr std::pair<std::string_view, Phase> kCommandPhases[] = {
    {"permute_small", Phase::sort},
    {"clear_cell_counts", Phase::grid_build},    {"clear_cell_starts", Phase::grid_build},
    {"grid_assign", Phase::grid_build},          {"scan_chunk_sums", Phase::grid_build},
    {"scan_chunk_write", Phase::grid_build},     {"grid_rows", Phase::grid_build},
    {"grid_scatter", Phase::grid_build},         {"grid_sort_cells", Phase::grid_build},
    {"collide_small", Phase::small_collision},   {"collide_bodies_small", Phase::small_collision},
    {"build_small_lists", Phase::small_collision},  {"collide_small_listed", Phase::small_collision},
    {"clear_outgrown", Phase::integrate_small},  {"mark_outgrown_lists", Phase::integrate_small},
    {"large_small_count", Phase::large_small},   {"large_forces", Phase::large_small},
    {"clear_reaction_counts", Phase::merge},     {"reaction_rank", Phase::merge},
    {"reaction_scatter", Phase::merge},          {"reaction_sort", Phase::merge},
    {"merge_reactions", Phase::merge},           {"integrate_small", Phase::integrate_small},
    {"integrate_large", Phase::integrate_large},
    // The fluid (host/cl_fluid_pipeline.h): its grid build uses the
    // small pipeline's kernels above.
    {"fluid_predict", Phase::integrate_small},   {"fluid_lambda", Phase::fluid_density},
    {"fluid_correct", Phase::fluid_correction},  {"fluid_velocity", Phase::fluid_viscosity},
    {"fluid_finish", Phase::fluid_viscosity},
    {"fluid_lambda_coupled", Phase::fluid_density},   {"fluid_correct_coupled", Phase::fluid_correction},
    {"fluid_finish_coupled", Phase::fluid_viscosity},
    // With rigid bodies (their reactions added in the same passes).
    {"fluid_lambda_bodies", Phase::fluid_density},    {"fluid_correct_bodies", Phase::fluid_correction},
    {"fluid_finish_bodies", Phase::fluid_viscosity},
    // The coupling's reaction gathers, one work-item per large particle.
    {"fluid_large_reaction", Phase::large_small},     {"fluid_large_drag", Phase::large_small},
    // The sph solver's passes.
    {"sph_density", Phase::fluid_density},            {"sph_force", Phase::fluid_force},
};

}  // namespace

void add_device_timings(const std::vector<LaunchLog::Timing>& timings, StepProfile& profile) {
  for (const LaunchLog::Timing& t : timings)
    for (const auto& [name, phase] : kCommandPhases)
      if (name == t.name) profile[phase] += t.ms;
}

void size_like(const SmallState& current, SmallState& next) {
  next.position.resize(current.position.size());
  next.velocity.resize(current.velocity.size());
  next.id.resize(current.id.size());
  next.angle.resize(current.angle.size());
  next.angular_velocity.resize(current.angular_velocity.size());
  next.contacts.resize(current.contacts.size());
}

void size_like(const LargeState& current, LargeState& next) {
  next.position.resize(current.position.size());
  next.velocity.resize(current.velocity.size());
  next.radius = current.radius;
  next.angle.resize(current.angle.size());
  next.angular_velocity.resize(current.angular_velocity.size());
  next.contacts.resize(current.contacts.size());
}

unsigned int integrate_large(const LargeState& current, const Loads& load, const PhysicsParams& physics,
                             LargeState& next) {
  size_like(current, next);
  return integrate_large_range(current, load, physics, next, 0, current.position.size());
}

unsigned int integrate_small_host(const SmallState& current, const Loads& load, const Loads& external,
                                  const PhysicsParams& physics, SmallState& next) {
  size_like(current, next);
  return SmallIntegration(current, load, external, physics, next).run(0, current.position.size());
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
  if (small && physics.small_fluid)  // no contacts: the step's length is what matters
    std::snprintf(hint, sizeof hint,
                  "Hint: dt = %g s; a fluid particle may move at most its radius in one step (the default dt "
                  "is 0.2 spacings at the speed of a fall over the domain); lower dt or the initial speeds.",
                  double(physics.dt));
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
