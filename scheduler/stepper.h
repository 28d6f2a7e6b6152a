// A Stepper advances the state by one step with one execution mode. The step
// is a short list of named phases, each timed into StepProfile.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "host/physics.h"
#include "host/state.h"
#include "host/step_types.h"
#include "host/step_profile.h"

namespace hetsim {

// Rebuilt every step: what the phases of one step read.
struct StepContext {
  long long step = 0;  // index of the step being taken (0 for the first)
  double time = 0.0;   // simulated time at its start
  std::vector<hs_wall> walls;
  // Rigid bodies: shapes and reaction sums (empty without bodies). Every
  // stepper calls advance_bodies() exactly once a step, shapes or not (Box2D
  // also moves the walls), after all reactions are in bodies.sums (device
  // totals added with add_fixed_sums), while the integration runs: Box2D's
  // step then fills the step's idle time.
  BodyContacts bodies;
  std::size_t body_count = 0;
  std::function<void()> advance_bodies = [] {};
};

class Stepper {
 public:
  virtual ~Stepper() = default;
  // Advances one step. Throws BlowUpError and leaves the state as it was.
  virtual void step(const StepContext& context) = 0;
  // Copies the current state out (from the device where it lives there).
  virtual void read_state(SmallState& small, LargeState& large) = 0;
  // Replaces the state between steps (a resumed checkpoint): the small
  // particles in the slot order given, with their ids. `pending_order` is a
  // Z order found but not yet applied (see pending_order()); a stepper that
  // does not defer orders applies it to the state at once.
  virtual void load_state(SmallState small, LargeState large, std::span<const std::uint32_t> pending_order) = 0;
  // The order the hetero mode's sort found during the last step, applied at
  // the next step's start (empty elsewhere): state that a checkpoint keeps.
  virtual std::vector<std::uint32_t> pending_order() const { return {}; }
  // One large particle, between steps (the demo drags it).
  virtual hs_float2 large_position(std::size_t i) = 0;
  virtual void set_large_velocity(std::size_t i, hs_float2 v) = 0;
  virtual OutsideReport last_outside() const = 0;
  virtual const StepProfile& last_profile() const = 0;
  // How many times the small grains' neighbour lists were built (0 where
  // the mode has none, or the scene turns them off).
  virtual long long neighbour_list_builds() const { return 0; }
  // ... and the oneTBB pool's lists of the large particles' candidates.
  virtual long long large_list_builds() const { return 0; }
  virtual std::string description() const = 0;
};

struct DeviceInfo;
enum class MemoryMode;
std::unique_ptr<Stepper> make_reference_stepper(const Scene& scene, const PhysicsParams& physics);
enum class SortMode;
std::unique_ptr<Stepper> make_hetero_stepper(const Scene& scene, const PhysicsParams& physics,
                                             const DeviceInfo& device, MemoryMode memory, SortMode sort);
std::unique_ptr<Stepper> make_cpu_stepper(const Scene& scene, const PhysicsParams& physics, SortMode sort);
// A fluid scene (scene.fluid): the reference (pool false) or the cpu mode,
// which may sort the fluid's slots in Z order.
std::unique_ptr<Stepper> make_fluid_stepper(const Scene& scene, const PhysicsParams& physics, bool pool,
                                            SortMode sort);
// A fluid scene on the device: the gpu mode (hetero false) or the hetero
// mode (which may sort), the large particles on the pool meanwhile.
std::unique_ptr<Stepper> make_fluid_device_stepper(const Scene& scene, const PhysicsParams& physics,
                                                   const DeviceInfo& device, bool hetero, MemoryMode memory,
                                                   SortMode sort);
std::unique_ptr<Stepper> make_gpu_stepper(const Scene& scene, const PhysicsParams& physics,
                                          const DeviceInfo& device);

}  // namespace hetsim
