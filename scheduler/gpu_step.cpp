// The gpu step (issue 2): the small-particle pipeline runs as OpenCL kernels;
// large particles step on the host with the reference's code, reading the
// device's grid back for large-small collision and writing the reaction
// forces to the device before integration.
#include "cl_small_pipeline.h"
#include "reference.h"
#include "step_common.h"
#include "stepper.h"

namespace hetsim {
namespace {

class GpuStepper final : public Stepper {
 public:
  GpuStepper(const Scene& scene, const PhysicsParams& physics, const DeviceInfo& device)
      : physics_(physics),
        domain_max_(scene.domain_max),
        grid_(make_small_grid(scene)),
        small_(initial_small_state(scene)),
        large_(initial_large_state(scene)),
        pipeline_(device, grid_, small_.position.size(), walls_at(scene, 0.0).size()) {
    pipeline_.upload(small_);
    external_force_.assign(small_.position.size(), hs_float2{0.0f, 0.0f});
  }

  void step(const StepContext& context) override {
    profile_.clear();
    const hs_small_params params =
        small_params(physics_, grid_, int(small_.position.size()), int(context.walls.size()));
    const bool coupled = !large_.position.empty();
    {
      PhaseTimer t(profile_, "grid build (device)");
      pipeline_.set_walls(context.walls);
      pipeline_.set_params(params);
      pipeline_.build_grid();
      pipeline_.collide();
    }
    if (coupled) {
      {
        PhaseTimer t(profile_, "read small state and grid");
        pipeline_.read_for_host(small_, cells_);
      }
      {
        PhaseTimer t(profile_, "large collision (host)");
        large_forces_reference(large_, small_, cells_, context.walls, physics_, large_force_,
                               external_force_);
        pipeline_.write_external_force(external_force_);
      }
    }
    unsigned int small_failure, large_failure = kNoFailure;
    int outside_count = 0, first_outside = -1;
    {
      PhaseTimer t(profile_, "integration");
      pipeline_.integrate();
      if (coupled) large_failure = integrate_large(large_, large_force_, physics_, large_next_);
      small_failure = pipeline_.finish(outside_count, first_outside);
    }
    if (small_failure != kNoFailure || large_failure != kNoFailure) {
      SmallState failed;
      failed.id = small_.id;
      pipeline_.commit();  // look at the failed values, then restore
      pipeline_.download(failed);
      pipeline_.commit();
      throw_if_blown_up(context.step, small_failure, large_failure, failed, large_next_, physics_);
    }
    pipeline_.commit();
    if (coupled) std::swap(large_, large_next_);
    outside_.small_count = outside_count;
    outside_.first_small_id = first_outside < 0 ? -1 : small_.id[std::size_t(first_outside)];
    count_large_outside(large_, grid_, domain_max_, outside_);
  }

  void read_state(SmallState& small, LargeState& large) override {
    pipeline_.download(small_);
    small = small_;
    large = large_;
  }
  OutsideReport last_outside() const override { return outside_; }
  const StepProfile& last_profile() const override { return profile_; }
  std::string description() const override {
    return "gpu (OpenCL small pipeline on " + pipeline_.device().name + ", large on the host)";
  }

 private:
  PhysicsParams physics_;
  std::array<float, 2> domain_max_;
  hs_grid grid_;
  SmallState small_;
  LargeState large_, large_next_;
  ClSmallPipeline pipeline_;
  CellGrid cells_;
  std::vector<hs_float2> external_force_, large_force_;
  OutsideReport outside_;
  StepProfile profile_;
};

}  // namespace

std::unique_ptr<Stepper> make_gpu_stepper(const Scene& scene, const PhysicsParams& physics,
                                          const DeviceInfo& device) {
  return std::make_unique<GpuStepper>(scene, physics, device);
}

}  // namespace hetsim
