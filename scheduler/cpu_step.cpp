// The cpu step: everything on the oneTBB pool, the small pipeline included.
//   (grid update or build ∥ large-large, then large-small where the lists serve it)
//   -> copy into cell order -> (small-small ∥ large-small where it searches the grid)
//   -> merge into the small loads -> (integrate small, finding the next cells ∥ integrate large)
#include <utility>

#include "scheduler/large_parallel.h"
#include "scheduler/parallel.h"
#include "host/reference.h"
#include "scheduler/small_parallel.h"
#include "scheduler/host_stepper.h"
#include "scheduler/zorder_sort.h"

namespace hetsim {
namespace {

class CpuStepper final : public HostStepper {
 public:
  CpuStepper(const Scene& scene, const PhysicsParams& physics, SortMode sort)
      : HostStepper(scene, physics), reorder_(sort), large_step_(large_, small_.position.size(), physics) {}

  void step(const StepContext& context) override {
    profile_.clear();
    PhaseTimer total(profile_, Phase::step);
    hs_small_params params = small_params(physics_, grid_, int(small_.position.size()), int(context.walls.size()));
    // Where the scene does not ask for lists, the small grains search the
    // grid (this mode's vector test of its candidates beats a list walk,
    // docs/performance.md, "Neighbour lists"), and only the pool lists its
    // candidates, with the small particles' drift tracked for it.
    if (!physics_.neighbour_skin_given) params.list_reach = 0.0f;
    const bool listed = params.list_reach > 0.0f;
    const bool drift_tracked = physics_.neighbour_skin > 0.0f;
    if (reorder_.mode() != SortMode::off && !small_.position.empty()) {
      // The safe point: nothing reads the small arrays until the grid build.
      PhaseTimer t(profile_, Phase::sort);
      cells_known_ = false;  // the slots move; their cells are found again
      reorder_.find_order(grid_, small_.position, small_.id, new_order_);
      if (!is_identity_order(new_order_)) {
        lists_.valid = false;  // the lists hold slots
        row_lengths_.forget();  // so do the lengths; and the next table's rows are no longer the slots'
        next_ids_current_ = false;  // the ids move with the slots
      }
      apply_order(new_order_, small_, order_scratch_);
    }
    size_like(small_, small_next_);
    size_like(large_, large_next_);
    const LargeParallel::ListUses large_lists = large_step_.list_use(drift_tracked, !lists_.valid, large_);
    // The grid build's counting sort is serial: the other thread meanwhile
    // takes the large particles' forces that do not need the grid.
    // Taken now: a step that throws from here on must not swap the cells again.
    const bool cells_known = std::exchange(cells_known_, false);
    parallel::invoke(
        [&] {
          PhaseTimer t(profile_, Phase::grid_build);
          if (!cells_known) return build_grid_parallel(grid_, small_.position, small_.id, cells_);
          std::swap(cells_.cell_of, next_cells_.cell_of);
          // Last step's grid, with the few particles that changed cell moved.
          if (update_grid_parallel(small_.id, next_cells_.cell_of, next_cells_.moves(), next_cells_.survey,
                                   grid_update_, cells_, small_.position.size() / kGridUpdateShare))
            return;
          build_grid_parallel(grid_, small_.position, small_.id, cells_, &next_cells_.survey);
        },
        [&] {
          {
            PhaseTimer t(profile_, Phase::large_large);
            large_step_.collide_without_small(large_, large_next_.contacts, context.walls, context.bodies, large_lists);
          }
          // Where the lists serve the large-small part, it needs no grid:
          // it runs here too, beside the build, and not beside the gather.
          if (!large_step_.small_part_reads_grid()) {
            PhaseTimer t(profile_, Phase::large_small);
            large_step_.collide_with_small(large_, view_without_cells(small_, grid_));
          }
        });
    {
      // Both collisions read the particles in cell order from one copy.
      PhaseTimer t(profile_, Phase::small_collision);
      fill_cell_ordered_copy(small_, cells_, context.walls, params.radius, cell_copy_);
      if (listed && !lists_.valid) build_small_lists_parallel(small_, cells_, params, lists_);
      else if (drift_tracked && !lists_.valid) lists_.origin = small_.position;  // an epoch without lists
    }
    unsigned int small_failure = HS_NO_FAILURE, large_failure = HS_NO_FAILURE;
    if (listed) row_lengths_.forget();  // the listed gather writes the rows without them
    const auto small_small = [&] {
      PhaseTimer t(profile_, Phase::small_collision);
      small_failure = listed ? small_forces_listed_parallel(small_, small_next_.contacts, cells_, lists_, context.walls,
                                                            context.bodies, params, small_load_)
                             : small_forces_parallel(small_, small_next_.contacts, cells_, context.bodies, params,
                                                     cell_copy_, small_load_, &row_lengths_);
    };
    if (large_step_.small_part_reads_grid())
      parallel::invoke(small_small, [&] {
        PhaseTimer t(profile_, Phase::large_small);
        large_step_.collide_with_small(large_, view_of(small_, cells_), &cell_copy_);
      });
    else
      small_small();
    {
      PhaseTimer t(profile_, Phase::merge);
      large_step_.merge_into(small_load_);
    }
    ListDrift drift{lists_.origin, params.list_drift2};
    next_cells_.previous = &cells_.cell_of;  // the moves are found against this step's grid
    parallel::invoke(
        [&] {
          PhaseTimer t(profile_, Phase::integrate_small);
          small_failure = std::min(small_failure, integrate_small_parallel(small_, small_load_, physics_, small_next_,
                                                                           &grid_, &next_cells_,
                                                                           drift_tracked ? &drift : nullptr,
                                                                           !next_ids_current_));
        },
        [&] {
          {
            PhaseTimer t(profile_, Phase::integrate_large);
            large_failure = large_step_.integrate(large_, large_next_);
          }
          PhaseTimer t(profile_, Phase::bodies);
          context.advance_bodies();  // Box2D, in the integration's idle time
        });
    // Both buffers hold the same ids now, whether the step is kept or not
    // (a failed step keeps small_, and small_next_ its copy). Not set where
    // the invoke threw: the other branch's exception may have cut the
    // integration's chunks short.
    next_ids_current_ = true;
    // The lists serve the next step unless a particle outgrew them, or one
    // was outside the grid (which their build could not see).
    const bool lists_serve_next = drift_tracked && cells_.outside_count == 0 && !drift.outgrown;
    lists_.valid = false;  // a failed step keeps a state they may not serve
    finish_step(context.step, small_failure, large_failure);  // throws on a blow-up, keeping the current state
    row_lengths_.swap_tables();  // as finish_step swapped the tables
    cells_known_ = true;  // next_cells_ holds the cells of the state kept
    lists_.valid = lists_serve_next;
  }

  void load_state(SmallState small, LargeState large, std::span<const std::uint32_t> pending_order) override {
    HostStepper::load_state(std::move(small), std::move(large), pending_order);
    cells_known_ = false;
    lists_.valid = false;
    row_lengths_.forget();
    large_step_.forget_lists();
    next_ids_current_ = false;
  }

  long long neighbour_list_builds() const override { return lists_.builds; }
  long long large_list_builds() const override { return large_step_.list_builds(); }

  std::string description() const override {
    return std::string("cpu (oneTBB pool, small and large, sort ") + sort_mode_name(reorder_.mode()) + ")";
  }

 private:
  SmallReorder reorder_;
  std::vector<std::uint32_t> new_order_;
  SmallOrderScratch order_scratch_;
  LargeParallel large_step_;
  CellOrderedCopy cell_copy_;
  SmallLists lists_;
  ContactRowLengths row_lengths_;  // of small_'s and small_next_'s contact tables
  KnownCells next_cells_;     // the integrated particles' cells, found by the integration
  GridUpdateScratch grid_update_;
  bool cells_known_ = false;  // whether next_cells_ describes small_
  bool next_ids_current_ = false;  // whether small_next_.id equals small_.id (the integration need not copy them)
};

}  // namespace

std::unique_ptr<Stepper> make_cpu_stepper(const Scene& scene, const PhysicsParams& physics, SortMode sort) {
  return std::make_unique<CpuStepper>(scene, physics, sort);
}

}  // namespace hetsim
