// The parameter panel's changes to a scene (see wavemachine_scene_edits.h).
#include "demos/wavemachine_scene_edits.h"

#include <algorithm>
#include <cmath>

namespace hetsim::demo {
namespace {

// sph holds neither large particles nor rigid bodies (Simulation refuses them).
Dropped drop_what_sph_refuses(Scene& scene) {
  if (!scene.fluid || scene.fluid->solver != FluidSolver::sph) return {};
  const Dropped dropped{scene.large.size(), scene.bodies.size()};
  scene.large.clear();
  scene.bodies.clear();
  return dropped;
}

// The fastest small particle's speed, m/s.
float fastest_small(const Scene& scene) {
  float fastest = 0.0f;
  for (const SmallParticle& p : scene.small) fastest = std::max(fastest, std::hypot(p.vx, p.vy));
  return fastest;
}

}  // namespace

SmallMaterial small_material(const Scene& scene) {
  return scene.fluid ? SmallMaterial::fluid : SmallMaterial::granular;
}

float downward_gravity(const Scene& scene) { return -scene.gravity[1]; }

void set_downward_gravity(Scene& scene, float g) { scene.gravity = {0.0f, -g}; }

Dropped set_small_material(Scene& scene, SmallMaterial material, const Scene& as_loaded) {
  if (material == SmallMaterial::granular) {
    scene.fluid.reset();
    return {};
  }
  if (!scene.fluid) scene.fluid = as_loaded.fluid ? *as_loaded.fluid : FluidMaterial{};
  return drop_what_sph_refuses(scene);
}

Dropped set_fluid_solver(Scene& scene, FluidSolver solver, const Scene& as_loaded) {
  if (!scene.fluid || scene.fluid->solver == solver) return {};
  FluidMaterial next;
  if (as_loaded.fluid && as_loaded.fluid->solver == solver) {
    next = *as_loaded.fluid;
  } else {
    next.solver = solver;
    if (solver == FluidSolver::sph) next.viscosity = kSphDefaultViscosity;
  }
  next.rest_density = scene.fluid->rest_density;
  next.smoothing = scene.fluid->smoothing;
  scene.fluid = next;
  return drop_what_sph_refuses(scene);
}

void choose_dt(Scene& scene, const Scene& as_loaded) {
  const bool files_material = scene.fluid.has_value() == as_loaded.fluid.has_value() &&
                              (!scene.fluid || scene.fluid->solver == as_loaded.fluid->solver);
  const bool slow_enough =
      as_loaded.dt && fastest_small(scene) * *as_loaded.dt <= kMaxMoveForFilesDt * scene.small_radius;
  scene.dt = files_material && slow_enough ? as_loaded.dt : std::nullopt;
}

}  // namespace hetsim::demo
