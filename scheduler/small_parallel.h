// The small-particle pipeline on the oneTBB pool (the cpu mode): the same
// shared functions as the kernels, compiled for the host, over parallel
// ranges. Each particle's result depends only on its own index, so the
// output is the same whatever the thread count.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <limits>
#include <span>
#include <utility>
#include <vector>

#include "host/physics.h"
#include "host/state.h"

namespace hetsim {

// The lowest and highest occupied cell: their rows bound the grid build's
// window (one division after the reduction, none per particle).
struct CellSurvey {
  int lowest = std::numeric_limits<int>::max(), highest = -1;  // no cell when lowest > highest
  void add(int cell) {
    if (cell < 0) return;
    lowest = std::min(lowest, cell);
    highest = std::max(highest, cell);
  }
  static CellSurvey combine(CellSurvey a, CellSurvey b) {
    return {std::min(a.lowest, b.lowest), std::max(a.highest, b.highest)};
  }
};

// Each particle's cell (hs_cell_index) into cell_of, in parallel.
CellSurvey survey_cells(const hs_grid& grid, std::span<const hs_float2> position, std::vector<int>& cell_of);

// Each particle's cell, then a serial counting sort (ascending id in each
// cell, as every back end stores them) over the occupied rows only: empty
// rows hold count 0 and start 0, an empty run like the full prefix sum's.
// With `known`, out.cell_of already holds the cells of `position` and
// `known` their survey (found by the last integration).
void build_grid_parallel(const hs_grid& grid, std::span<const hs_float2> position, std::span<const std::int32_t> id,
                         CellGrid& out, const CellSurvey* known = nullptr);

// The cells of the integrated positions, found in the integration's pass
// instead of another pass over the positions in the next grid build.
// Given `previous` (the cells of the grid this step built, over the same
// slots), also the slots whose cell differs from it: the moves the next
// build applies (update_grid_parallel). About one particle in 500 changes
// cell in a step of the peer's beds.
struct KnownCells {
  std::vector<int> cell_of;
  CellSurvey survey;
  const std::vector<int>* previous = nullptr;
  std::vector<unsigned int> moved;  // in no order (threads append as they find them)
  std::atomic<std::size_t> moved_count{0};
  std::span<const unsigned int> moves() const { return {moved.data(), moved_count.load()}; }
};

// The scratch of update_grid_parallel, kept from step to step.
struct GridUpdateScratch {
  struct Edit {
    int cell;
    std::int32_t id;
    unsigned int slot;
    bool arrives;
  };
  std::vector<Edit> edits;  // by cell
  struct Group {
    int cell;                           // an edited cell
    int span_first;                     // cells [span_first, cell) shift with it; none where it begins a region
    std::size_t first_edit, last_edit;  // its edits
    int shift;                          // how far the starts shift before its own edits
  };
  std::vector<Group> groups;
  struct SlotRange {
    unsigned int begin, end;
  };
  std::vector<SlotRange> regions;   // the slots that move
  std::vector<unsigned int> slots;  // the regions' old slots, at their old places
};

// Brings `out`, last step's grid over the same slots, to the cells now in
// out.cell_of. `moved` lists (in any order) every slot whose cell differs
// from `previous`, the cells `out` was built from; `survey` is the new
// cells'. The result is build_grid_parallel's, bit for bit: a moved
// particle leaves its cell and joins its new one in id order, and only the
// cells between a move's two ends, whose starts it shifts, are written
// (each edited cell with the cells before it on its own, in parallel).
// Returns false, having changed nothing, where the update would not serve:
// a move to or from outside the grid, a change in the window of occupied
// rows, or more than `most_moved` moves.
bool update_grid_parallel(std::span<const std::int32_t> id, std::span<const int> previous,
                          std::span<const unsigned int> moved, const CellSurvey& survey, GridUpdateScratch& scratch,
                          CellGrid& out, std::size_t most_moved);
// Past one particle in kGridUpdateShare changing cell, the counting sort
// is the cheaper (bench_grid_update, docs/performance.md "The grid update").
inline constexpr std::size_t kGridUpdateShare = 64;

// The length of each row of the small particles' two contact tables (the
// place of its end marker, or the width), as the cpu gather left them.
// With them the gather reads no line of a row that holds nothing, and
// writes no end marker that is already in its place: the table's bytes are
// the same, and a bed where most particles touch nothing (1M falling
// grains: 0.03 contacts a particle) no longer moves two cache lines a
// particle for a 4-byte marker (docs/performance.md, "The rows' lengths").
// Each table's lengths are known only while nothing else has written it.
struct ContactRowLengths {
  std::vector<std::uint8_t> current, next;  // of small.contacts, and of the next_contacts it writes
  bool current_known = false, next_known = false;
  void forget() { current_known = next_known = false; }
  // After the step's swap of the two tables.
  void swap_tables() {
    std::swap(current, next);
    std::swap(current_known, next_known);
  }
};

// Each small particle's force from its neighbours, the walls and the
// bodies: the sums hs_small_force and add_body_forces_in_run give, bit for
// bit, computed slot by slot over the copy (fill_cell_ordered_copy, after
// build_grid_parallel), with the walls the copy was filled for.
// Writes the particles' contact table rows to next_contacts; returns the
// failure of a row that overflowed (small_forces_reference's). With
// `lengths`, reads and keeps the rows' lengths (the same rows written).
unsigned int small_forces_parallel(const SmallState& small, std::vector<hs_contact>& next_contacts,
                                   const CellGrid& grid, const BodyContacts& bodies, const hs_small_params& params,
                                   const CellOrderedCopy& copy, Loads& out, ContactRowLengths* lengths = nullptr);

// The small particles' neighbour lists on the host (cl/neighbours.h): the
// same layout the device's have.
struct SmallLists {
  std::vector<unsigned int> entries;  // HS_LIST_WIDTH per slot
  std::vector<unsigned int> count;    // per slot; HS_LIST_UNUSABLE: the grid serves it
  std::vector<hs_float2> origin;      // where each particle was at the build
  bool valid = false;                 // they serve the current state
  long long builds = 0;
};

// The lists from this step's grid (hs_build_small_list), in parallel.
void build_small_lists_parallel(const SmallState& small, const CellGrid& grid, const hs_small_params& params,
                                SmallLists& lists);

// small_forces_parallel's sums from the lists (hs_small_force_listed), slot
// by slot: the same bits. Needs no cell-ordered copy.
unsigned int small_forces_listed_parallel(const SmallState& small, std::vector<hs_contact>& next_contacts,
                                          const CellGrid& grid, const SmallLists& lists,
                                          std::span<const hs_wall> walls, const BodyContacts& bodies,
                                          const hs_small_params& params, Loads& out);

// Whether some integrated particle has moved too far from where the lists
// were built (hs_list_outgrown) for them to serve the next step: found by
// the integration, from the positions it has just written.
struct ListDrift {
  std::span<const hs_float2> origin;  // per slot, where each particle was at the build
  float drift2 = 0.0f;                // hs_small_params::list_drift2
  bool outgrown = false;              // the answer
};

// The copy of the particles in the grid's cell order (in parallel), with
// the cells that this step's walls may reach for disks of `radius`.
void fill_cell_ordered_copy(const SmallState& small, const CellGrid& grid, std::span<const hs_wall> walls,
                            float radius, CellOrderedCopy& copy);

// Returns the failure code (HS_NO_FAILURE when all is well). `load` holds
// the large particles' reactions (LargeParallel::merge_into). With
// next_cells, also each integrated particle's cell in `grid`; with drift,
// whether a particle outgrew the lists. copy_ids false: next.id holds
// current.id already (the cpu step keeps both buffers' ids equal while no
// reorder or load changes them), and the 8 bytes a particle of the copy
// are not moved.
unsigned int integrate_small_parallel(const SmallState& current, const Loads& load,
                                      const PhysicsParams& physics,
                                      SmallState& next, const hs_grid* grid = nullptr,
                                      KnownCells* next_cells = nullptr, ListDrift* drift = nullptr,
                                      bool copy_ids = true);

}  // namespace hetsim
