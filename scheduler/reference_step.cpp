// The reference step: every phase single-threaded on the host.
#include "reference.h"
#include "step_common.h"
#include "stepper.h"

namespace hetsim {
namespace {

class ReferenceStepper final : public Stepper {
 public:
  ReferenceStepper(const Scene& scene, const PhysicsParams& physics)
      : physics_(physics),
        domain_max_(scene.domain_max),
        grid_(make_small_grid(scene)),
        small_(initial_small_state(scene)),
        large_(initial_large_state(scene)) {
    external_force_.assign(small_.position.size(), hs_float2{0.0f, 0.0f});
  }

  void step(const StepContext& context) override {
    profile_.clear();
    const hs_small_params params =
        small_params(physics_, grid_, int(small_.position.size()), int(context.walls.size()));
    {
      PhaseTimer t(profile_, "grid build");
      build_grid_reference(grid_, small_.position, small_.id, cells_);
    }
    {
      PhaseTimer t(profile_, "small-small and small-wall collision");
      small_forces_reference(small_, cells_, context.walls, params, small_force_);
    }
    {
      PhaseTimer t(profile_, "large collision");
      large_forces_reference(large_, small_, cells_, context.walls, physics_, large_force_,
                             external_force_);
    }
    unsigned int small_failure, large_failure;
    {
      PhaseTimer t(profile_, "integration");
      small_failure = integrate_small_host(small_, small_force_, external_force_, physics_, small_next_);
      large_failure = integrate_large(large_, large_force_, physics_, large_next_);
    }
    throw_if_blown_up(context.step, small_failure, large_failure, small_next_, large_next_, physics_);
    std::swap(small_, small_next_);
    std::swap(large_, large_next_);
    outside_.small_count = cells_.outside_count;
    outside_.first_small_id = cells_.first_outside;
    count_large_outside(large_, grid_, domain_max_, outside_);
  }

  void read_state(SmallState& small, LargeState& large) override {
    small = small_;
    large = large_;
  }
  OutsideReport last_outside() const override { return outside_; }
  const StepProfile& last_profile() const override { return profile_; }
  std::string description() const override { return "reference (single-threaded host)"; }

 private:
  PhysicsParams physics_;
  std::array<float, 2> domain_max_;
  hs_grid grid_;
  SmallState small_, small_next_;
  LargeState large_, large_next_;
  CellGrid cells_;
  std::vector<hs_float2> small_force_, external_force_, large_force_;
  OutsideReport outside_;
  StepProfile profile_;
};

}  // namespace

std::unique_ptr<Stepper> make_reference_stepper(const Scene& scene, const PhysicsParams& physics) {
  return std::make_unique<ReferenceStepper>(scene, physics);
}

}  // namespace hetsim
