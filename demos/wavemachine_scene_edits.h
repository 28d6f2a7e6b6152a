// The parameter panel's changes to a scene (wavemachine_panel.h), apart
// from ImGui so that the tests can check them. Each edits a copy of the
// running state (Simulation::scene_now, through Demo::restart_with);
// `as_loaded` is the scene file as loaded (Demo::scene).
#pragma once

#include <cstddef>

#include "hetsim/simulation.h"

namespace hetsim::demo {

// What the small particles are.
enum class SmallMaterial { fluid, granular };
SmallMaterial small_material(const Scene& scene);

// The downward pull, m/s^2: gravity is (0, -g).
float downward_gravity(const Scene& scene);
void set_downward_gravity(Scene& scene, float g);

// What a switch to the sph solver took out: it holds neither large
// particles nor rigid bodies. They stay out when switching back to pbf (a
// reset, R, brings them back): put back where they were loaded they would
// overlap the liquid that has moved since.
struct Dropped {
  std::size_t large = 0, bodies = 0;
};

// Grains: the fluid material goes. A liquid: the file's fluid material when
// it has one, else the default pbf one; with sph, what it refuses goes.
Dropped set_small_material(Scene& scene, SmallMaterial material, const Scene& as_loaded);

// The liquid's solver (no-op for grains). The fluid material becomes the
// file's where the file uses that solver, else that solver's defaults (the
// viscosity means a different thing in each); the rest density and the
// smoothing are kept.
Dropped set_fluid_solver(Scene& scene, FluidSolver solver, const Scene& as_loaded);

// The step after any change: the file's dt where the scene is of the
// file's material and solver again and no small particle would move more
// than kMaxMoveForFilesDt radii in such a step (sph's start throws a few
// at tens of m/s); else none, so that derive_physics derives it for the
// new material and state (the contact time for grains, the Courant step at
// the fall speed or the fastest particle for pbf, the sound speed's for
// sph). scene_now() fixes dt at the running step, which the new material
// may not take (sph refuses a step above h / c).
inline constexpr float kMaxMoveForFilesDt = 0.5f;
void choose_dt(Scene& scene, const Scene& as_loaded);

}  // namespace hetsim::demo
