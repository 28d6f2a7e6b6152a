// Particle state as structure-of-arrays. Slot order may differ from id order
// (later sorting reorders slots); ids are the particles' indices in the scene.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "cl/bodies.h"
#include "cl/platform.h"
#include "cl/types.h"
#include "host/scene.h"

namespace hetsim {

struct SmallState {
  std::vector<hs_float2> position;  // 8 bytes each
  std::vector<hs_float2> velocity;
  std::vector<std::int32_t> id;     // id of the particle in each slot
};

struct LargeState {
  std::vector<hs_float2> position;
  std::vector<hs_float2> velocity;
  std::vector<float> radius;
};

SmallState initial_small_state(const Scene& scene);
LargeState initial_large_state(const Scene& scene);

// The small-particle grid: the slots of cell c's particles are
// cell_particles[cell_start[c] .. cell_start[c] + cell_count[c]), in
// ascending particle id.
struct CellGrid {
  hs_grid grid{};
  std::vector<int> cell_of;  // per particle; -1 outside the grid
  std::vector<unsigned int> cell_start, cell_count, cell_particles;
  int outside_count = 0;
  int first_outside = -1;  // lowest id outside the grid, -1 when none
  // The cpu mode's build fills only the cells of occupied rows,
  // [window_first, window_last); all others hold count 0 and start 0.
  std::size_t window_first = 0, window_last = 0;
};

// The small particles' positions and velocities in a grid's cell order
// (slot s holds particle cell_particles[s]), as separate coordinates: a
// cell row's candidates are then contiguous, four to a vector load
// (lane_tests.h). Padded past the last slot.
struct CellOrderedCopy {
  std::vector<float> x, y, vx, vy;
};

// The rigid bodies as the particles see them during one step: their shapes,
// the contact parameters, and where each contact's reaction is summed
// (HS_BODY_SUM_WORDS words per body: force x, force y, torque, each a 64-bit
// fixed-point integer, see hs_add_body_forces). Empty without bodies.
struct BodyContacts {
  std::span<const hs_body_shape> shapes;
  hs_body_params params{};
  unsigned int* sums = nullptr;
  // The small grid's cells under the shapes: only small particles there can
  // touch one (see body_cell_runs).
  std::span<const hs_cell_run> runs;
  bool empty() const { return shapes.empty(); }
  // `force` plus the forces from every shape on a disk (host paths).
  hs_float2 add(hs_float2 force, hs_float2 p, hs_float2 v, float radius, float inv_mass) const {
    return empty() ? force : hs_add_body_forces(force, p, v, radius, inv_mass, shapes.data(), params, sums);
  }
};

}  // namespace hetsim
