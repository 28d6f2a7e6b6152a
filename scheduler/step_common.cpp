#include "scheduler/step_common.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string_view>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

unsigned int SmallIntegration::run_one_at_a_time(std::size_t lo, std::size_t hi) const {
  unsigned int failure = HS_NO_FAILURE;
  for (std::size_t i = lo; i != hi; ++i) {
    if (next_id) next_id[i] = id[i];
    hs_float2 p = position[i], v = velocity[i];
    float a = angle[i], w = angular_velocity[i];
    const hs_float2 f = force[i] + (external_force ? external_force[i] : hs_float2{0.0f, 0.0f});
    const float t = torque[i] + (external_torque ? external_torque[i] : 0.0f);
    int code = hs_integrate(&p, &v, f, inv_mass, gravity, dt, radius);
    const int spin = hs_integrate_rotation(&a, &w, t, inv_inertia, dt);
    if (code == HS_STEP_OK) code = spin;
    next_position[i] = p;
    next_velocity[i] = v;
    next_angle[i] = a;
    next_angular_velocity[i] = w;
    if (code != HS_STEP_OK) failure = std::min(failure, hs_failure(unsigned(id[i]), code));
  }
  return failure;
}

#if defined(__SSE2__)
namespace {

// Whether p is on a 16-byte boundary (what a streaming store needs).
bool on_16_bytes(const void* p) { return reinterpret_cast<std::uintptr_t>(p) % 16 == 0; }

}  // namespace

template <bool kStream, bool kExternal>
unsigned int SmallIntegration::run_four_wide(std::size_t lo, std::size_t hi) const {
  unsigned int failure = HS_NO_FAILURE;
  std::size_t i = lo;
  // kStream: the velocities, spins, angles and ids are written past the
  // caches (the positions are not: the cells are found from them next).
  const auto store = [](float* to, __m128 v) {
    if constexpr (kStream) _mm_stream_ps(to, v);
    else _mm_storeu_ps(to, v);
  };
  // hs_integrate's and hs_integrate_rotation's operations in the same order,
  // so every lane gives the same bits. A batch where some lane failed (a
  // non-finite value or a step longer than the radius) is done again one at
  // a time, which writes the same values and finds the codes.
  const __m128 inv_mass4 = _mm_set1_ps(inv_mass), inv_inertia4 = _mm_set1_ps(inv_inertia), dt4 = _mm_set1_ps(dt);
  const __m128 gravity2 = _mm_setr_ps(gravity.x, gravity.y, gravity.x, gravity.y);
  const __m128 radius2 = _mm_set1_ps(radius * radius);
  const __m128 magnitude = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
  const __m128 infinity = _mm_set1_ps(std::numeric_limits<float>::infinity());
  const auto finite = [&](__m128 x) { return _mm_cmplt_ps(_mm_and_ps(x, magnitude), infinity); };
  const __m128 pi = _mm_set1_ps(HS_PI), minus_pi = _mm_set1_ps(-HS_PI), two_pi = _mm_set1_ps(HS_TWO_PI);
  const auto load2 = [](const hs_float2* v) { return _mm_loadu_ps(&v->x); };  // two particles' x, y
  // What is added to the loads: the external buffers, or +0 where the
  // loads hold the reactions (no buffer read).
  const auto external2 = [&](std::size_t k) {
    if constexpr (kExternal) return load2(external_force + k);
    else return _mm_setzero_ps();
  };
  const auto external4 = [&](std::size_t k) {
    if constexpr (kExternal) return _mm_loadu_ps(external_torque + k);
    else return _mm_setzero_ps();
  };
  for (; i + 4 <= hi; i += 4) {
    __m128 all_finite = _mm_castsi128_ps(_mm_set1_epi32(-1));
    __m128 step2[2];
    for (std::size_t h = 0; h < 2; ++h) {
      const std::size_t k = i + 2 * h;
      const __m128 acceleration =
          _mm_add_ps(_mm_mul_ps(_mm_add_ps(load2(force + k), external2(k)), inv_mass4), gravity2);
      const __m128 v = _mm_add_ps(load2(velocity + k), _mm_mul_ps(acceleration, dt4));
      const __m128 step = _mm_mul_ps(v, dt4);
      const __m128 p = _mm_add_ps(load2(position + k), step);
      store(&next_velocity[k].x, v);
      _mm_storeu_ps(&next_position[k].x, p);
      all_finite = _mm_and_ps(all_finite, _mm_and_ps(finite(p), finite(v)));
      step2[h] = _mm_mul_ps(step, step);
    }
    const __m128 moved2 = _mm_add_ps(_mm_shuffle_ps(step2[0], step2[1], _MM_SHUFFLE(2, 0, 2, 0)),
                                     _mm_shuffle_ps(step2[0], step2[1], _MM_SHUFFLE(3, 1, 3, 1)));
    const __m128 w = _mm_add_ps(_mm_loadu_ps(angular_velocity + i),
                                _mm_mul_ps(_mm_mul_ps(_mm_add_ps(_mm_loadu_ps(torque + i), external4(i)),
                                                      inv_inertia4),
                                           dt4));
    const __m128 turned = _mm_add_ps(_mm_loadu_ps(angle + i), _mm_mul_ps(w, dt4));
    const __m128 above = _mm_cmpgt_ps(turned, pi), below = _mm_cmple_ps(turned, minus_pi);
    const __m128 wrapped = _mm_or_ps(_mm_and_ps(above, _mm_sub_ps(turned, two_pi)),
                                     _mm_andnot_ps(above, _mm_or_ps(_mm_and_ps(below, _mm_add_ps(turned, two_pi)),
                                                                    _mm_andnot_ps(below, turned))));
    store(next_angular_velocity + i, w);
    store(next_angle + i, wrapped);
    // The ids' bits, moved as floats' (no arithmetic touches them).
    if (next_id)
      store(reinterpret_cast<float*>(next_id + i),
            _mm_castsi128_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(id + i))));
    all_finite = _mm_and_ps(all_finite, _mm_and_ps(finite(w), finite(wrapped)));
    const int failed = (_mm_movemask_ps(all_finite) ^ 0xf) | _mm_movemask_ps(_mm_cmpgt_ps(moved2, radius2));
    if (failed != 0) {
      if constexpr (kStream) _mm_sfence();  // the streamed values before they are written again
      failure = std::min(failure, run_one_at_a_time(i, i + 4));
    }
  }
  // Streaming stores are ordered by a fence only: the chunk's values are
  // out before the pool hands them on.
  if constexpr (kStream) _mm_sfence();
  return std::min(failure, run_one_at_a_time(i, hi));
}
#endif

unsigned int SmallIntegration::run(std::size_t lo, std::size_t hi) const {
#if defined(__SSE2__)
  // Streamed from the chunk's first particle whose values start on a
  // 16-byte boundary in every array (a chunk may start anywhere).
  if (stream && on_16_bytes(next_velocity) && on_16_bytes(next_angular_velocity) && on_16_bytes(next_angle) &&
      on_16_bytes(next_id)) {
    const std::size_t aligned = std::min(hi, (lo + 3) / 4 * 4);
    return std::min(run_one_at_a_time(lo, aligned), external_force ? run_four_wide<true, true>(aligned, hi)
                                                                    : run_four_wide<true, false>(aligned, hi));
  }
  return external_force ? run_four_wide<false, true>(lo, hi) : run_four_wide<false, false>(lo, hi);
#else
  return run_one_at_a_time(lo, hi);
#endif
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
  return SmallIntegration(current, load, &external, physics, next).run_one_at_a_time(0, current.position.size());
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
