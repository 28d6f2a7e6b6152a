// The gpu step: everything as OpenCL kernels on one in-order queue, the large
// particles too, one work-item per large particle (the naive mapping whose
// uneven work the paper argues against; the baseline for the hetero mode).
//   grid build -> small-small -> large-large, large-small, reaction merge
//   -> integrate small, integrate large
#include "host/fixed_point.h"
#include "host/cl_large_pipeline.h"
#include "host/cl_small_pipeline.h"
#include "scheduler/step_common.h"
#include "scheduler/stepper.h"
#include "scheduler/zorder_sort.h"

namespace hetsim {
namespace {

class GpuStepper final : public Stepper {
 public:
  GpuStepper(const Scene& scene, const PhysicsParams& physics, const DeviceInfo& device)
      : physics_(physics),
        domain_max_(scene.domain_max),
        grid_(make_small_grid(scene)),
        ids_(initial_small_state(scene).id),
        radius_(initial_large_state(scene).radius),
        // Profiling on: the phases come from the device's events.
        small_(device, grid_, ids_.size(), walls_at(scene, 0.0).size(), true),
        large_(small_.share(), initial_large_state(scene), physics) {
    small_.upload(initial_small_state(scene));
  }

  void step(const StepContext& context) override {
    profile_.clear();
    PhaseTimer total(profile_, Phase::step);
    const std::size_t walls = context.walls.size();
    small_.set_walls(context.walls);
    small_.set_params(small_params(physics_, grid_, int(ids_.size()), int(walls)));
    large_.set_params(large_params(physics_, radius_.size(), ids_.size(), walls));
    small_.set_bodies(context.bodies, context.body_count);
    small_.build_grid();
    small_.collide();
    large_.collide(small_.buffers());
    const bool has_bodies = !context.bodies.empty();
    cl::Event read;
    if (has_bodies) read = small_.read_body_sums(device_body_sums_);
    small_.integrate();
    large_.integrate();
    small_.queue().flush();
    if (has_bodies) {  // Box2D runs while the device integrates
      PhaseTimer t(profile_, Phase::body_reactions, SpanKind::wait);
      read.wait();
    }
    {
      PhaseTimer t(profile_, Phase::bodies);
      if (has_bodies) add_fixed_sums({context.bodies.sums, HS_BODY_SUM_WORDS * context.body_count}, device_body_sums_);
      context.advance_bodies();
    }
    int outside_count = 0, first_outside = -1;
    const unsigned int small_failure = small_.finish(outside_count, first_outside);
    const unsigned int large_failure = large_.status();
    add_device_timings(small_.launch_log().collect(), profile_);
    if (small_failure != HS_NO_FAILURE || large_failure != HS_NO_FAILURE) {
      SmallState small_failed;
      LargeState large_failed;
      small_failed.id = ids_;
      small_.commit();  // look at the failed values, then restore
      large_.commit();
      small_.download(small_failed);
      large_.download(large_failed);
      small_.commit();
      large_.commit();
      throw_if_blown_up(context.step, small_failure, large_failure, small_failed, large_failed, physics_);
    }
    small_.commit();
    large_.commit();
    outside_.small_count = outside_count;
    outside_.first_small_id = first_outside;
    if (!radius_.empty()) {
      large_.download(large_cache_, false);
      count_large_outside(large_cache_, grid_, domain_max_, outside_);
    }
  }

  void read_state(SmallState& small, LargeState& large) override {
    small_.download(small);
    small.id = ids_;
    large_.download(large);
  }
  void load_state(SmallState small, LargeState large, std::span<const std::uint32_t> pending_order) override {
    if (!pending_order.empty()) {
      SmallOrderScratch scratch;
      apply_order(pending_order, small, scratch);
    }
    small_.upload(small);
    ids_ = std::move(small.id);
    large_.upload(large);
    large_cache_ = {};
    outside_ = {};
  }
  hs_float2 large_position(std::size_t i) override {
    if (large_cache_.position.empty()) large_.download(large_cache_, false);
    return large_cache_.position[i];
  }
  void set_large_velocity(std::size_t i, hs_float2 v) override { large_.set_velocity(i, v); }
  OutsideReport last_outside() const override { return outside_; }
  const StepProfile& last_profile() const override { return profile_; }
  long long neighbour_list_builds() const override { return small_.list_builds(); }

  std::string description() const override {
    return "gpu (OpenCL: small and large particles, one work-item per particle, on " + small_.device().name + ")";
  }

 private:
  PhysicsParams physics_;
  std::array<float, 2> domain_max_;
  hs_grid grid_;
  std::vector<std::int32_t> ids_;
  std::vector<float> radius_;
  ClSmallPipeline small_;
  ClLargePipeline large_;
  LargeState large_cache_;
  std::vector<unsigned int> device_body_sums_;
  OutsideReport outside_;
  StepProfile profile_;
};

}  // namespace

std::unique_ptr<Stepper> make_gpu_stepper(const Scene& scene, const PhysicsParams& physics,
                                          const DeviceInfo& device) {
  return std::make_unique<GpuStepper>(scene, physics, device);
}

}  // namespace hetsim
