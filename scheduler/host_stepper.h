// What the steppers that keep the whole state in host memory (reference and
// cpu) share: the state, its double buffers, and the end of a step.
#pragma once

#include "scheduler/step_common.h"
#include "scheduler/stepper.h"
#include "scheduler/zorder_sort.h"

namespace hetsim {

class HostStepper : public Stepper {
 public:
  HostStepper(const Scene& scene, const PhysicsParams& physics)
      : physics_(physics),
        domain_max_(scene.domain_max),
        grid_(make_small_grid(scene)),
        small_(initial_small_state(scene)),
        large_(initial_large_state(scene)) {}

  void read_state(SmallState& small, LargeState& large) override {
    small = small_;
    large = large_;
  }
  void load_state(SmallState small, LargeState large, std::span<const std::uint32_t> pending_order) override {
    if (!pending_order.empty()) {
      SmallOrderScratch scratch;
      apply_order(pending_order, small, scratch);
    }
    small_ = std::move(small);
    large_ = std::move(large);
    outside_ = {};
  }
  hs_float2 large_position(std::size_t i) override { return large_.position[i]; }
  void set_large_velocity(std::size_t i, hs_float2 v) override { large_.velocity[i] = v; }
  OutsideReport last_outside() const override { return outside_; }
  const StepProfile& last_profile() const override { return profile_; }

 protected:
  // Keeps the integrated state, or throws and keeps the current one.
  void finish_step(long long step, unsigned int small_failure, unsigned int large_failure) {
    throw_if_blown_up(step, small_failure, large_failure, small_next_, large_next_, physics_);
    std::swap(small_, small_next_);
    std::swap(large_, large_next_);
    outside_.small_count = cells_.outside_count;
    outside_.first_small_id = cells_.first_outside;
    count_large_outside(large_, grid_, domain_max_, outside_);
  }

  PhysicsParams physics_;
  std::array<float, 2> domain_max_;
  hs_grid grid_;
  SmallState small_, small_next_;
  LargeState large_, large_next_;
  CellGrid cells_;
  Loads small_load_;
  OutsideReport outside_;
  StepProfile profile_;
};

}  // namespace hetsim
