// libFuzzer target: the scene loader and the physics derived from a scene.
// Any input must either give a scene whose derivation succeeds or throw
// hetsim::Error (a SceneError naming the field); anything else escaping,
// a sanitizer report, a hang or runaway memory is a defect. The run's bounds
// (-timeout, -rss_limit_mb) are set by scripts/sanitize_check.sh.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "host/errors.h"
#include "host/fluid_sph.h"
#include "host/physics.h"
#include "host/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const hetsim::Scene scene = hetsim::parse_scene(text, "<fuzz>");
    const hetsim::PhysicsParams physics = hetsim::derive_physics(scene);
    const hs_grid grid = hetsim::make_small_grid(scene);
    (void)hetsim::small_params(physics, grid, int(scene.small.size()), 0);
    // The walls at the start and part way through a rocking period.
    for (const double t : {0.0, 0.37, 1.0e6}) (void)hetsim::walls_at(scene, t);
    if (scene.fluid) (void)hetsim::make_solver_setup(scene, physics);
  } catch (const hetsim::Error&) {
    // Refused with a message: the expected outcome for bad input.
  }
  return 0;
}
