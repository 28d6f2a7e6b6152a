// The reference step: every phase single-threaded on the host.
#include "scheduler/host_stepper.h"
#include "host/reference.h"

#include <algorithm>

namespace hetsim {
namespace {

class ReferenceStepper final : public HostStepper {
 public:
  using HostStepper::HostStepper;

  void step(const StepContext& context) override {
    profile_.clear();
    PhaseTimer total(profile_, Phase::step);
    const hs_small_params params =
        small_params(physics_, grid_, int(small_.position.size()), int(context.walls.size()));
    {
      PhaseTimer t(profile_, Phase::grid_build);
      build_grid_reference(grid_, small_.position, small_.id, cells_);
    }
    size_like(small_, small_next_);
    size_like(large_, large_next_);
    unsigned int small_failure, large_failure;
    {
      PhaseTimer t(profile_, Phase::small_collision);
      small_failure = small_forces_reference(small_, small_next_.contacts, cells_, context.walls, context.bodies,
                                             params, small_load_);
    }
    {
      PhaseTimer t(profile_, Phase::large_large);
      large_forces_without_small_reference(large_, large_next_.contacts, context.walls, context.bodies, physics_,
                                           large_sums_);
    }
    {
      PhaseTimer t(profile_, Phase::large_small);
      add_large_small_forces_reference(large_, small_, cells_, physics_, large_sums_, external_load_);
    }
    large_failure = loads_of(large_sums_, large_load_);
    {
      PhaseTimer t(profile_, Phase::integrate_small);
      small_failure = std::min(small_failure,
                               integrate_small_host(small_, small_load_, external_load_, physics_, small_next_));
    }
    {
      PhaseTimer t(profile_, Phase::integrate_large);
      large_failure = std::min(large_failure, integrate_large(large_, large_load_, physics_, large_next_));
    }
    {
      PhaseTimer t(profile_, Phase::bodies);
      context.advance_bodies();
    }
    finish_step(context.step, small_failure, large_failure);
  }

  std::string description() const override { return "reference (single-threaded host)"; }

 private:
  std::vector<hs_disk_sum> large_sums_;
  Loads large_load_;
  Loads external_load_;  // the small particles' reactions from the large ones
};

}  // namespace

std::unique_ptr<Stepper> make_reference_stepper(const Scene& scene, const PhysicsParams& physics) {
  return std::make_unique<ReferenceStepper>(scene, physics);
}

}  // namespace hetsim
