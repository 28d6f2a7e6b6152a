// The public API: load a scene, step, read particles by id. It pulls in no
// oneTBB, OpenCL C++ or scheduler types: the execution machinery stays
// behind Simulation::Engine.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "host/modes.h"
#include "host/physics.h"
#include "host/rigid_bodies.h"
#include "host/scene.h"
#include "host/step_profile.h"
#include "host/step_types.h"
#include "hetsim/simulation_state.h"

namespace hetsim {

struct SimulationOptions {
  Mode mode = Mode::hetero;
  std::string device;  // selector, see select_device(); "" = default
  int threads = 0;     // oneTBB worker threads; 0 = all cores
  bool shared_memory = true;  // hetero mode: zero-copy buffers (else explicit copies)
  SortMode sort = SortMode::off;  // Z-order sorting of small particles (hetero and cpu modes)
};

struct ParticleRecord {
  Group group;
  int id;
  float x, y, vx, vy, radius;
  float angle = 0.0f;             // rad, in (-pi, pi]
  float angular_velocity = 0.0f;  // rad/s, counter-clockwise
};

class Simulation {
 public:
  // Throws SceneError (bad dt, domain too fine, too many particles for the
  // device) or DeviceError; nothing runs then.
  Simulation(Scene scene, SimulationOptions options);
  ~Simulation();
  Simulation(Simulation&&) noexcept;
  Simulation& operator=(Simulation&&) noexcept;

  // One step. A BlowUpError leaves the last good state in place.
  void step();

  long long steps_taken() const { return steps_; }
  double time() const { return double(steps_) * double(physics_.dt); }
  const Scene& scene() const { return scene_; }
  const PhysicsParams& physics() const { return physics_; }
  Mode mode() const { return options_.mode; }
  std::string description() const;

  // Every particle, small then large, each group in id order. Refreshed in
  // place when read after a step: the particle count never changes, so the
  // vector's storage stays put for the Simulation's life (the Python
  // module's arrays are views of it).
  const std::vector<ParticleRecord>& particles();
  ParticleRecord small_particle(int id);
  ParticleRecord large_particle(int id);

  // The id of the small particle in each array slot (Z-order sorting
  // permutes slots; ids never change).
  std::vector<std::int32_t> small_slot_ids();

  double kinetic_energy();     // translation and rotation, J
  double rotational_energy();  // the rotation's share, sum of I w^2 / 2 with I = m r^2 / 2
  std::array<double, 2> momentum();  // of the particles

  // A fluid scene's density now relative to rest, rho_i / rho0', of every
  // small particle in id order (empty for grains), the walls counted as the
  // boundary (docs/physics.md, "The fluid"); large particles and bodies are
  // left out, so beside them it reads low.
  std::vector<float> fluid_relative_density();

  // The free rigid bodies now (empty when the scene has none), and the
  // reaction the particles put on body b in the last step (force x, y and
  // torque about its centre of mass).
  std::vector<BodyRecord> bodies() const;
  std::array<double, 3> body_reaction(std::size_t b) const;
  // Interaction (the demo's mouse), on every back end. A kinematic disk of
  // `radius` that follows `target` and pushes particles and bodies; an empty
  // target removes it. In a scene without bodies the first call brings in
  // Box2D (walls then follow its bodies, see rigid_bodies.h).
  void set_pointer(std::optional<std::array<float, 2>> target, float radius);
  std::optional<std::array<float, 2>> pointer() const;
  // Large particle `id` is pulled towards `target` from the next step on:
  // its velocity is set each step to (target - x) / kDragLag, at most
  // kDragSpeed. An empty target lets it go.
  void drag_large(int id, std::optional<std::array<float, 2>> target);
  static constexpr float kDragLag = 0.05f;   // s
  static constexpr float kDragSpeed = 3.0f;  // m/s
  // The large particle nearest `point` whose disk (grown by `slack`) holds it, or -1.
  int large_particle_at(std::array<float, 2> point, float slack);

  // The wall segments now (where Box2D has them, in a scene with bodies).
  std::vector<hs_wall> walls_now() const;

  // Changes a wall group's motion from the next step on (the demo's rocking
  // controls). The caller keeps the walls continuous (see wavemachine.cpp).
  void set_wall_motion(std::size_t group, const WallMotion& motion);
  // The current state as a scene that starts now: particles where they are,
  // oscillating walls' phases advanced to the current time. A new
  // Simulation from it continues this one (in another mode, say). Walls with
  // a constant velocity are not advanced: they restart from the scene.
  Scene scene_now();

  // The whole state now, and back: a Simulation of the same scene (any
  // mode, memory, sort or thread count) restored from it continues exactly
  // as this one does, bit for bit, except for Box2D's contact cache
  // (docs/reliability.md, "Checkpoint and resume"). restore() throws Error
  // when the state does not fit the scene (its counts, its ids).
  SimulationState state();
  void restore(const SimulationState& state);
  // A hash of the scene as loaded (not its file name) and its derived
  // physics: a checkpoint names the scene it belongs to.
  std::uint64_t scene_identity() const { return scene_identity_; }

  // Particles outside the domain during the last step.
  OutsideReport outside() const;
  const StepProfile& last_profile() const;
  // How many times this run's stepper built the grains' neighbour lists
  // (scene small.neighbour_skin; 0 in the reference mode, which has none).
  long long neighbour_list_builds() const;
  // ... and the steps that rebuilt the large particles' lists on the oneTBB
  // pool (the cpu and hetero modes; 0 elsewhere): with the small ones, and
  // when a large particle outgrows them.
  long long large_list_builds() const;

 private:
  void refresh_snapshot();
  Scene scene_;
  SimulationOptions options_;
  PhysicsParams physics_;
  struct Engine;  // the worker pool (capped at options.threads) and the stepper
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<RigidWorld> rigid_;  // with bodies only
  std::vector<unsigned int> body_sums_;
  std::vector<hs_cell_run> body_runs_;
  hs_grid small_grid_{};
  int dragged_ = -1;
  std::array<float, 2> drag_target_{};
  long long steps_ = 0;
  long long snapshot_step_ = -1;
  std::uint64_t scene_identity_ = 0;
  std::vector<ParticleRecord> snapshot_;
};

}  // namespace hetsim
