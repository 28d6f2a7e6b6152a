// The reference: a plain single-threaded implementation of the whole model,
// the oracle every kernel and parallel path is tested against. Clarity over
// speed; it calls the same contact math (cl/contact.h, cl/gather.h) as the kernels.
#pragma once

#include <span>
#include <vector>

#include "host/physics.h"
#include "host/state.h"

namespace hetsim {

// Counting sort of particles into cells, then each cell in ascending id: the
// order every back end uses, whatever the order of the arrays.
void build_grid_reference(const hs_grid& grid, std::span<const hs_float2> position, std::span<const std::int32_t> id,
                          CellGrid& out);
void sort_cells_by_id(std::span<const std::int32_t> id, CellGrid& grid);

// Force and torque on every small particle from small particles, walls and
// bodies, with their contact table rows written to `next_contacts` (sized
// like small.contacts). Returns min(hs_failure(id, HS_STEP_CONTACTS_FULL))
// over particles whose row overflowed, or HS_NO_FAILURE.
unsigned int small_forces_reference(const SmallState& small, std::vector<hs_contact>& next_contacts,
                                    const CellGrid& grid, std::span<const hs_wall> walls, const BodyContacts& bodies,
                                    const hs_small_params& params, Loads& out);

// Adds the bodies' contacts to the small particles in one run of cells
// (after the small-small ones; the order every back end uses), continuing
// each particle's row. Returns the overflow failure like the above.
unsigned int add_body_forces_in_run(const SmallState& small, std::vector<hs_contact>& next_contacts,
                                    const CellGrid& grid, const BodyContacts& bodies, const hs_small_params& params,
                                    const hs_cell_run& run, Loads& out);

// The slots [begin, end) of grid.cell_particles in a run of cells.
struct SlotSpan {
  unsigned int begin, end;
};
SlotSpan slots_of_run(const CellGrid& grid, const hs_cell_run& run);

// Forces and torques on large particles, in two parts that continue one sum
// per particle (host/large_contact.h), kept in `sums` between them: first
// from large particles, walls and bodies (no grid needed); then from small
// particles, found through the small grid (for each large particle, the cells
// its bounding box overlaps), with the reactions on the small particles
// written to small_external (sized to the small count; overwritten).
void large_forces_without_small_reference(const LargeState& large, std::vector<hs_contact>& next_contacts,
                                          std::span<const hs_wall> walls, const BodyContacts& bodies,
                                          const PhysicsParams& physics, std::vector<hs_disk_sum>& sums);
void add_large_small_forces_reference(const LargeState& large, const SmallState& small, const CellGrid& grid,
                                      const PhysicsParams& physics, std::vector<hs_disk_sum>& sums,
                                      Loads& small_external);

// The loads of summed disks, and min(hs_failure(index, HS_STEP_CONTACTS_FULL))
// over those whose row overflowed (the large particles' encoding).
unsigned int loads_of(std::span<const hs_disk_sum> sums, Loads& out);

}  // namespace hetsim
