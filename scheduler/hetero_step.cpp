// The heterogeneous step (Harada, Fig. 2 and 3): the GPU control thread runs
// the small pipeline on the device while the oneTBB pool runs the large
// particles, with two synchronisations:
//
//   control thread   grid build ─────┐ sync 1 ┌ small-small collision ─┐ sync 2 ┌ integrate small
//   oneTBB pool      large-large ────┴────────┴ large-small, merge ─────┴ integrate large, Box2D
//
// Sync 1: the grid is built before large-small collision reads it.
// Sync 2: the large-small forces are merged before integration reads them.
//
// Large-large, large-wall and large-body forces need no grid: the pool takes
// them while the device builds it. With Z-order sorting the pool first sorts
// the particles by the positions the grid build is reading (both only read
// them); the new order is applied at the start of the next step, before any
// kernel, by a gather on the device.
#include "host/fixed_point.h"
#include "host/cl_small_pipeline.h"
#include "scheduler/control_thread.h"
#include "scheduler/large_parallel.h"
#include "host/reference.h"
#include "scheduler/step_common.h"
#include "scheduler/stepper.h"
#include "scheduler/zorder_sort.h"

namespace hetsim {
namespace {

class HeteroStepper final : public Stepper {
 public:
  HeteroStepper(const Scene& scene, const PhysicsParams& physics, const DeviceInfo& device, MemoryMode memory,
                SortMode sort)
      : physics_(physics),
        reorder_(sort),
        domain_max_(scene.domain_max),
        grid_(make_small_grid(scene)),
        ids_(initial_small_state(scene).id),
        large_(initial_large_state(scene)),
        large_step_(large_, ids_.size(), physics) {
    // The pipeline is created, and only ever used, on the control thread.
    control_.post([&] {
      pipeline_ = std::make_unique<ClSmallPipeline>(device, grid_, ids_.size(), walls_at(scene, 0.0).size(),
                                                    false, memory);
      pipeline_->upload(initial_small_state(scene));
    }).get();
  }
  ~HeteroStepper() override {
    control_.post([&] { pipeline_.reset(); }).get();
  }

  void step(const StepContext& context) override {
    profile_.clear();
    const hs_small_params params = small_params(physics_, grid_, int(ids_.size()), int(context.walls.size()));
    const bool coupled = !large_.position.empty() && !ids_.empty();
    const bool sorting = reorder_.mode() != SortMode::off && !ids_.empty();
    const bool reorder_now = order_pending_;  // read by both threads: a copy
    std::future<std::span<const hs_float2>> grid_started = control_.post([&, reorder_now] {
      if (reorder_now) pipeline_->apply_order(new_order_);  // the safe point: before any kernel of the step
      pipeline_->set_walls(context.walls);
      pipeline_->set_params(params);
      pipeline_->set_bodies(context.bodies, context.body_count);
      const std::span<const hs_float2> positions = sorting ? pipeline_->positions_for_host() : std::span<const hs_float2>{};
      pipeline_->build_grid();
      pipeline_->queue().flush();
      return positions;
    });
    if (reorder_now) {
      apply_order<std::int32_t>(new_order_, ids_, scratch_ids_);
      order_pending_ = false;
    }
    const std::span<const hs_float2> positions = grid_started.get();
    if (sorting) {
      PhaseTimer t(profile_, "Z-order sort (pool, during the grid build)");
      reorder_.find_order(grid_, positions, ids_, new_order_);
      order_pending_ = true;
    }
    std::future<HostAccess> grid_built = control_.post([&] {
      HostAccess access = coupled ? pipeline_->open_host_access() : HostAccess{};
      if (sorting) pipeline_->release_positions();
      pipeline_->collide();
      pipeline_->queue().flush();
      return access;
    });
    {
      PhaseTimer t(profile_, "large-large collision (pool, during the grid build)");
      large_step_.collide_without_small(large_, context.walls, context.bodies);
    }
    HostAccess access;
    {
      PhaseTimer t(profile_, "sync 1: wait for the grid", SpanKind::wait);
      access = grid_built.get();
    }
    if (!coupled) access.small.grid = grid_;
    {
      PhaseTimer t(profile_, "large-small collision (pool)");
      large_step_.collide_with_small(large_, access.small);
    }
    {
      PhaseTimer t(profile_, "merge large-small forces (pool)");
      if (coupled) large_step_.merge(access.external_force);
    }
    const bool has_bodies = !context.bodies.empty();
    std::future<void> body_sums_read = control_.post([&] {
      if (coupled) pipeline_->close_host_access();
      // Read before the integration is enqueued, so it waits for the
      // collision only.
      cl::Event read;
      if (has_bodies) read = pipeline_->read_body_sums(device_body_sums_);
      pipeline_->integrate();
      pipeline_->queue().flush();
      if (has_bodies) read.wait();
    });
    std::future<unsigned int> integrated =
        control_.post([&] { return pipeline_->finish(outside_count_, first_outside_); });
    unsigned int small_failure, large_failure;
    {
      PhaseTimer t(profile_, "integrate large (pool)");
      large_failure = large_step_.integrate(large_, large_next_);
    }
    if (has_bodies) {
      {
        PhaseTimer t(profile_, "wait for the device's body reactions", SpanKind::wait);
        body_sums_read.get();
      }
      PhaseTimer t(profile_, "rigid bodies: Box2D step (pool)");
      add_fixed_sums({context.bodies.sums, HS_BODY_SUM_WORDS * context.body_count}, device_body_sums_);
      context.advance_bodies();
    } else {
      body_sums_read.get();
      context.advance_bodies();  // walls only, where Box2D moves them; a no-op without Box2D
    }
    {
      PhaseTimer t(profile_, "sync 2: wait for the small integration", SpanKind::wait);
      small_failure = integrated.get();
    }
    if (small_failure != HS_NO_FAILURE || large_failure != HS_NO_FAILURE) {
      SmallState failed;
      failed.id = ids_;
      control_.post([&] {
        pipeline_->commit();  // look at the failed values, then restore
        pipeline_->download(failed);
        pipeline_->commit();
      }).get();
      throw_if_blown_up(context.step, small_failure, large_failure, failed, large_next_, physics_);
    }
    control_.post([&] { pipeline_->commit(); }).get();
    std::swap(large_, large_next_);
    outside_.small_count = outside_count_;
    outside_.first_small_id = first_outside_;
    count_large_outside(large_, grid_, domain_max_, outside_);
  }

  void read_state(SmallState& small, LargeState& large) override {
    control_.post([&] { pipeline_->download(small); }).get();
    small.id = ids_;
    large = large_;
  }
  hs_float2 large_position(std::size_t i) override { return large_.position[i]; }
  void set_large_velocity(std::size_t i, hs_float2 v) override { large_.velocity[i] = v; }
  OutsideReport last_outside() const override { return outside_; }
  const StepProfile& last_profile() const override { return profile_; }
  std::string description() const override {
    return std::string("hetero (OpenCL small pipeline on a control thread, large on the oneTBB pool, ") +
           memory_mode_name(pipeline_->memory()) + " memory, sort " + sort_mode_name(reorder_.mode()) + ", device " +
           pipeline_->device().name + ")";
  }

 private:
  PhysicsParams physics_;
  SmallReorder reorder_;
  std::vector<std::uint32_t> new_order_;
  bool order_pending_ = false;
  std::vector<std::int32_t> scratch_ids_;
  std::array<float, 2> domain_max_;
  hs_grid grid_;
  std::vector<std::int32_t> ids_;  // id of each slot, following the device's order
  LargeState large_, large_next_;
  LargeParallel large_step_;
  std::vector<unsigned int> device_body_sums_;
  int outside_count_ = 0, first_outside_ = -1;
  OutsideReport outside_;
  StepProfile profile_;
  std::unique_ptr<ClSmallPipeline> pipeline_;
  ControlThread control_;  // last: joined first, while the rest still exists
};

}  // namespace

std::unique_ptr<Stepper> make_hetero_stepper(const Scene& scene, const PhysicsParams& physics,
                                             const DeviceInfo& device, MemoryMode memory, SortMode sort) {
  return std::make_unique<HeteroStepper>(scene, physics, device, memory, sort);
}

}  // namespace hetsim
