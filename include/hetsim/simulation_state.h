// The whole state of a Simulation between steps: what a checkpoint keeps
// (hetsim/checkpoint.h) and Simulation::restore puts back.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "host/rigid_bodies.h"
#include "host/scene.h"
#include "host/state.h"

namespace hetsim {

struct SimulationState {
  long long step = 0;
  double time = 0.0;  // step * dt, kept to check it
  // In slot order (Z-order sorting permutes slots), with each slot's id;
  // large particles in id order (their radii are the scene's).
  SmallState small;
  LargeState large;
  // The hetero mode's Z order found in the last step, applied at the next
  // step's start (empty when none): the sort's only state between steps.
  std::vector<std::uint32_t> pending_order;
  // Each wall group's motion now (the demo changes them).
  std::vector<std::optional<WallMotion>> wall_motions;
  // Box2D: whether it runs (a scene with bodies, or the pointer brought it
  // in), and every body's pose (RigidWorld::poses()).
  bool rigid = false;
  std::vector<BodyPose> body_poses;
  float pointer_radius = 0.0f;  // 0: no pointer
  std::array<float, 2> pointer_target{0.0f, 0.0f};
  // The large particle being dragged (-1: none) and its target.
  int dragged = -1;
  std::array<float, 2> drag_target{0.0f, 0.0f};
};

}  // namespace hetsim
