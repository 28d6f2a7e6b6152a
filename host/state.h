// Particle state as structure-of-arrays. Slot order may differ from id order
// (later sorting reorders slots); ids are the particles' indices in the scene.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "cl/bodies.h"
#include "cl/platform.h"
#include "cl/types.h"
#include "host/scene.h"

namespace hetsim {

// Each particle's contact table row (cl/contact.h) follows it: slot s owns
// contacts[s * width, (s + 1) * width), keyed by the partners' ids.
struct SmallState {
  std::vector<hs_float2> position;  // 8 bytes each
  std::vector<hs_float2> velocity;
  std::vector<std::int32_t> id;     // id of the particle in each slot
  std::vector<float> angle;         // rad, in (-pi, pi]
  std::vector<float> angular_velocity;  // rad/s, counter-clockwise
  std::vector<hs_contact> contacts;     // HS_SMALL_CONTACTS per slot
};

// Whether a new slot order (slot k takes slot order[k]'s particle) keeps
// every particle where it is: then what holds slots (the neighbour lists)
// stays good.
inline bool is_identity_order(std::span<const std::uint32_t> order) {
  for (std::size_t k = 0; k < order.size(); ++k)
    if (order[k] != k) return false;
  return true;
}

struct LargeState {
  std::vector<hs_float2> position;
  std::vector<hs_float2> velocity;
  std::vector<float> radius;
  std::vector<float> angle;
  std::vector<float> angular_velocity;
  std::vector<hs_contact> contacts;  // PhysicsParams::contacts_per_large per particle
};

// What a step's contact phases leave for the integration: each slot's force
// and torque.
struct Loads {
  std::vector<hs_float2> force;
  std::vector<float> torque;
  void resize(std::size_t n) {
    force.resize(n);
    torque.resize(n);
  }
  void assign_zero(std::size_t n) {
    force.assign(n, hs_float2{0.0f, 0.0f});
    torque.assign(n, 0.0f);
  }
};

// A table of `rows` empty rows of `width`.
std::vector<hs_contact> empty_contact_table(std::size_t rows, std::size_t width);
// Every entry after a row's end set to an empty one: the same table, as the
// contact law reads it, in one canonical form (checkpoints compare bytes).
void clear_past_row_ends(std::vector<hs_contact>& table, std::size_t width);

SmallState initial_small_state(const Scene& scene);
LargeState initial_large_state(const Scene& scene);  // rows of large_contact_table_width(scene)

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
  // The cpu mode's builds and updates each give the grid a version no other
  // grid had (0: none). An update from version v records v in updated_from
  // and the cells whose start or count it rewrote in `changed`; every other
  // cell is as v had it. After a build updated_from is 0.
  std::uint64_t version = 0, updated_from = 0;
  struct CellRange {
    std::size_t first, last;  // cells [first, last]
  };
  std::vector<CellRange> changed;  // ascending, disjoint
};

// The small particles' positions in a grid's cell order (slot s holds
// particle cell_particles[s]), as separate coordinates: a cell row's
// candidates are then contiguous, four to a vector load (lane_tests.h).
// Padded past the last slot. What only a touching pair needs (velocities,
// spins, ids) is read from the state through cell_particles: about one
// candidate in fifteen touches, so copying it for all cost more than the
// scattered loads (docs/performance.md, "The walls near a cell").
struct CellOrderedCopy {
  std::vector<float> x, y;
  std::vector<int> cell;  // slot s's cell, as the grid build found it
  // For each cell (x, y), the slots of cells x - 1 .. x + 1 of row y
  // (clipped to the grid): one of the three runs a particle there searches.
  // Only the rows a particle in the grid can search are held: first_run_row
  // and on, rows -1 and ny included as empty runs (runs_origin below).
  struct SlotRange {
    unsigned int begin, end;
  };
  std::vector<SlotRange> row_runs;
  int first_run_row = 0;
  std::uint64_t runs_version = 0;  // the version of the grid the runs are of (CellGrid::version)
  std::vector<CellGrid::CellRange> runs_to_refill;  // scratch: the runs an update's changed cells read
  // The run of row y - 1 for cell c = y * nx + x is row_runs[c -
  // runs_origin(nx)]; those of rows y and y + 1 follow at + nx and + 2 nx.
  std::ptrdiff_t runs_origin(int nx) const { return std::ptrdiff_t(first_run_row + 1) * nx; }
  // Per cell, laid out as row_runs: nonzero where some wall's line may pass
  // within a disk's reach of a particle in the cell. Where it is zero, every
  // wall's first test (the distance to its line) rules the wall out.
  std::vector<std::uint8_t> walls_near;
  // The walls it was marked for, which the gather sums (so the marks and
  // the sum cannot disagree), and the disks' radius it was marked for.
  std::vector<hs_wall> walls;
  float radius = 0.0f;
  // Cell c's mark is walls_near[c - marks_origin(nx)].
  std::ptrdiff_t marks_origin(int nx) const { return std::ptrdiff_t(first_run_row) * nx; }
  bool walls_may_reach(int c, int nx) const { return walls_near[std::size_t(c - marks_origin(nx))] != 0; }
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
  // Adds the contacts of every shape with a disk to its sum (host paths).
  void add(hs_disk_sum& sum, hs_float2 p, hs_float2 v, float radius, float omega, float inv_mass) const {
    if (!empty()) hs_add_body_contacts(&sum, p, v, radius, omega, inv_mass, shapes.data(), params, sums);
  }
};

}  // namespace hetsim
