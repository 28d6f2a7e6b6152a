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
#include "host/cl_small_pipeline.h"
#include "host/fixed_point.h"
#include "scheduler/control_thread.h"
#include "scheduler/large_parallel.h"
#include "scheduler/step_common.h"
#include "scheduler/stepper.h"
#include "scheduler/zorder_sort.h"

namespace hetsim {
namespace {

// The device side of the step: the small pipeline, which lives on the
// control thread (created, used and destroyed there). Each call posts one
// stretch of the step's device work, between the synchronisations, and
// returns at once with its future. Jobs capture values and members only.
class DeviceSide {
 public:
  DeviceSide(const Scene& scene, const DeviceInfo& device, const hs_grid& grid,
             MemoryMode memory) {
    control_.post([&] {
      const SmallState initial = initial_small_state(scene);
      // Profiling on: the device's phases come from its events.
      pipeline_ = std::make_unique<ClSmallPipeline>(device, grid, initial.id.size(), walls_at(scene, 0.0).size(),
                                                    true, memory);
      pipeline_->upload(initial);
    }).get();
  }
  ~DeviceSide() {
    control_.post([&] { pipeline_.reset(); }).get();
  }

  // What the step needs of the device, decided once per step.
  struct Shape {
    bool coupled;  // large and small particles both exist: the pool reads the grid
    bool sorting;  // the pool sorts the small particles during the grid build
    bool bodies;   // the device sums reactions on rigid bodies
  };

  // Start of the step: a pending order applied (the safe point: before any
  // kernel), the walls, parameters and bodies set, the grid build enqueued.
  // The future gives the positions the grid build reads when sorting, and
  // whether the step rebuilds the small particles' lists.
  struct Started {
    std::span<const hs_float2> positions;
    bool lists_rebuilt;
  };
  std::future<Started> start_step(const StepContext& context, const hs_small_params& params,
                                  const std::vector<std::uint32_t>* new_order, Shape shape) {
    return control_.post([this, &context, params, new_order, shape] {
      if (new_order) pipeline_->apply_order(*new_order);
      pipeline_->set_walls(context.walls);
      pipeline_->set_params(params);
      pipeline_->set_bodies(context.bodies, context.body_count);
      const auto positions = shape.sorting ? pipeline_->positions_for_host() : std::span<const hs_float2>{};
      pipeline_->build_grid();
      pipeline_->queue().flush();
      return Started{positions, pipeline_->lists_to_build()};
    });
  }

  // Sync 1: the grid built, the host's access to it (once the pool is done
  // with the positions), then the small collision enqueued.
  std::future<HostAccess> after_grid(Shape shape) {
    return control_.post([this, shape] {
      HostAccess access = shape.coupled ? pipeline_->open_host_access() : HostAccess{};
      if (shape.sorting) pipeline_->release_positions();
      pipeline_->collide();
      pipeline_->queue().flush();
      return access;
    });
  }

  // After the merge: the external force handed back, the bodies' reaction
  // sums read (`body_sums`, once the first future is ready), the
  // integration enqueued; the second future is sync 2, with the failure
  // report of the small integration.
  struct Integration {
    std::future<void> body_sums;
    std::future<unsigned int> small_failure;
  };
  Integration integrate(Shape shape, std::vector<unsigned int>& body_sums) {
    Integration posted;
    posted.body_sums = control_.post([this, shape, &body_sums] {
      if (shape.coupled) pipeline_->close_host_access();
      // Read before the integration is enqueued, so it waits for the
      // collision only.
      cl::Event read;
      if (shape.bodies) read = pipeline_->read_body_sums(body_sums);
      pipeline_->integrate();
      pipeline_->queue().flush();
      if (shape.bodies) read.wait();
    });
    posted.small_failure = control_.post([this] {
      const unsigned int failure = pipeline_->finish(outside_.small_count, outside_.first_small_id);
      timings_ = pipeline_->launch_log().collect();
      return failure;
    });
    return posted;
  }

  // The integrated state becomes current.
  void commit() {
    control_.post([this] { pipeline_->commit(); }).get();
  }
  // The values that failed (ids as given), then the state before the step.
  SmallState failed_values_and_restore(const std::vector<std::int32_t>& ids) {
    SmallState failed;
    failed.id = ids;
    control_.post([&] {
      pipeline_->commit();
      pipeline_->download(failed);
      pipeline_->commit();
    }).get();
    return failed;
  }
  void download(SmallState& small) {
    control_.post([&] { pipeline_->download(small); }).get();
  }
  void upload(const SmallState& small) {
    control_.post([&] { pipeline_->upload(small); }).get();
  }
  // Of the last finished step: small particles outside the grid, and each
  // device command's time.
  const OutsideReport& outside() const { return outside_; }
  const std::vector<LaunchLog::Timing>& timings() const { return timings_; }
  MemoryMode memory() const { return pipeline_->memory(); }
  const std::string& device_name() const { return pipeline_->device().name; }
  long long list_builds() const { return pipeline_->list_builds(); }

  // While a step's scope unwinds with an exception, waits for the work it
  // posted, so no job runs into the next step's.
  class DrainOnUnwind {
   public:
    explicit DrainOnUnwind(DeviceSide& device) : device_(device), exceptions_(std::uncaught_exceptions()) {}
    ~DrainOnUnwind() {
      if (std::uncaught_exceptions() > exceptions_) device_.control_.drain();
    }
    DrainOnUnwind(const DrainOnUnwind&) = delete;
    DrainOnUnwind& operator=(const DrainOnUnwind&) = delete;

   private:
    DeviceSide& device_;
    int exceptions_;
  };

 private:
  std::unique_ptr<ClSmallPipeline> pipeline_;
  OutsideReport outside_;  // written by the finishing job, read after it
  std::vector<LaunchLog::Timing> timings_;  // the same
  ControlThread control_;  // last: joined first, while the rest still exists
};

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
        large_step_(large_, ids_.size(), physics),
        device_(scene, device, grid_, memory) {}

  void step(const StepContext& context) override {
    profile_.clear();
    PhaseTimer total(profile_, Phase::step);
    const DeviceSide::Shape shape{!large_.position.empty() && !ids_.empty(),
                                  reorder_.mode() != SortMode::off && !ids_.empty(), !context.bodies.empty()};
    const DeviceSide::DrainOnUnwind drain(device_);
    const hs_small_params params = small_params(physics_, grid_, int(ids_.size()), int(context.walls.size()));
    auto grid_started = device_.start_step(context, params, order_pending_ ? &new_order_ : nullptr, shape);
    take_pending_order();
    const DeviceSide::Started started = grid_started.get();
    sort_during_grid_build(shape, started.positions);
    auto grid_built = device_.after_grid(shape);
    size_like(large_, large_next_);
    const LargeParallel::ListUses large_lists =
        large_step_.list_use(params.list_reach > 0.0f, started.lists_rebuilt, large_);
    run(Phase::large_large, [&] {
      large_step_.collide_without_small(large_, large_next_.contacts, context.walls, context.bodies, large_lists);
    });
    HostAccess access = wait(Phase::sync_grid, grid_built);
    if (!shape.coupled) access.small.grid = grid_;
    run(Phase::large_small, [&] { large_step_.collide_with_small(large_, access.small); });
    run(Phase::merge, [&] { if (shape.coupled) large_step_.merge(access.external_force, access.external_torque); });
    DeviceSide::Integration integration = device_.integrate(shape, device_body_sums_);
    const unsigned int large_failure = run(Phase::integrate_large, [&] { return large_step_.integrate(large_, large_next_); });
    advance_bodies(context, shape, integration.body_sums);
    const unsigned int small_failure = wait(Phase::sync_integration, integration.small_failure);
    add_device_timings(device_.timings(), profile_);
    end_step(context.step, small_failure, large_failure);
  }

  void read_state(SmallState& small, LargeState& large) override {
    device_.download(small);
    small.id = ids_;
    large = large_;
  }
  void load_state(SmallState small, LargeState large, std::span<const std::uint32_t> pending_order) override {
    device_.upload(small);
    ids_ = std::move(small.id);
    large_ = std::move(large);
    new_order_.assign(pending_order.begin(), pending_order.end());
    order_pending_ = !pending_order.empty();
    outside_ = {};
    large_step_.forget_lists();
  }
  std::vector<std::uint32_t> pending_order() const override {
    return order_pending_ ? new_order_ : std::vector<std::uint32_t>{};
  }
  hs_float2 large_position(std::size_t i) override { return large_.position[i]; }
  void set_large_velocity(std::size_t i, hs_float2 v) override { large_.velocity[i] = v; }
  OutsideReport last_outside() const override { return outside_; }
  const StepProfile& last_profile() const override { return profile_; }
  long long neighbour_list_builds() const override { return device_.list_builds(); }
  long long large_list_builds() const override { return large_step_.list_builds(); }

  std::string description() const override {
    return std::string("hetero (OpenCL small pipeline on a control thread, large on the oneTBB pool, ") +
           memory_mode_name(device_.memory()) + " memory, sort " + sort_mode_name(reorder_.mode()) + ", device " +
           device_.device_name() + ")";
  }

 private:
  template <class F>
  auto run(Phase phase, F&& work) -> decltype(work()) {
    PhaseTimer t(profile_, phase);
    return work();
  }
  template <class T>
  T wait(Phase phase, std::future<T>& posted) {
    PhaseTimer t(profile_, phase, SpanKind::wait);
    return posted.get();
  }

  // The order found last step was handed to the device with this step's
  // start; the slots' ids follow it.
  void take_pending_order() {
    if (!order_pending_) return;
    apply_order<std::int32_t>(new_order_, ids_, scratch_ids_);
    order_pending_ = false;
  }
  // On the pool, reading the positions the device's grid build reads.
  void sort_during_grid_build(DeviceSide::Shape shape, std::span<const hs_float2> positions) {
    if (!shape.sorting) return;
    PhaseTimer t(profile_, Phase::sort);
    reorder_.find_order(grid_, positions, ids_, new_order_);
    order_pending_ = true;
  }
  // Box2D steps once the device's reactions on the bodies are in; walls
  // only (or nothing) without bodies.
  void advance_bodies(const StepContext& context, DeviceSide::Shape shape, std::future<void>& body_sums_read) {
    if (!shape.bodies) {
      body_sums_read.get();
      return run(Phase::bodies, context.advance_bodies);
    }
    wait(Phase::body_reactions, body_sums_read);
    PhaseTimer t(profile_, Phase::bodies);
    add_fixed_sums({context.bodies.sums, HS_BODY_SUM_WORDS * context.body_count}, device_body_sums_);
    context.advance_bodies();
  }
  // Keeps the integrated state, or throws with the failed values and keeps
  // the state before the step.
  void end_step(long long step, unsigned int small_failure, unsigned int large_failure) {
    if (small_failure != HS_NO_FAILURE || large_failure != HS_NO_FAILURE)
      throw_if_blown_up(step, small_failure, large_failure, device_.failed_values_and_restore(ids_), large_next_,
                        physics_);
    device_.commit();
    std::swap(large_, large_next_);
    outside_ = device_.outside();
    count_large_outside(large_, grid_, domain_max_, outside_);
  }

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
  OutsideReport outside_;
  StepProfile profile_;
  DeviceSide device_;  // last: its control thread stops first, while the rest still exists
};

}  // namespace

std::unique_ptr<Stepper> make_hetero_stepper(const Scene& scene, const PhysicsParams& physics,
                                             const DeviceInfo& device, MemoryMode memory, SortMode sort) {
  return std::make_unique<HeteroStepper>(scene, physics, device, memory, sort);
}

}  // namespace hetsim
