// The rigid-body side, simulated by Box2D 2.4: the scene's free bodies and,
// with them, its wall groups. A rocking group (rotation about a fixed pivot)
// becomes a heavy body on a motorised revolute joint whose motor drives it
// along the group's motion; a translating group, a kinematic body; a static
// group, a static body. The particles see the bodies' shapes and the walls
// where Box2D has them, and each step's reactions from the particles go back
// to the free bodies as a force and a torque before Box2D steps.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "cl/bodies.h"
#include "cl/types.h"
#include "host/physics.h"
#include "host/scene.h"

class b2World;
class b2Body;
class b2RevoluteJoint;

namespace hetsim {

// A free body now, for drawing, tests and scene_now().
struct BodyRecord {
  BodyShape shape;
  std::vector<std::array<float, 2>> outline;  // world vertices (box, polygon); empty for a circle
  std::array<float, 2> position;              // of the body's origin (a circle's centre)
  float angle;
  float radius;  // circle
  std::array<float, 2> centre;  // of mass
  std::array<float, 2> velocity;  // of the centre of mass
  float angular_velocity;
  float mass, inertia;  // inertia about the centre of mass
};

// The runs of small-grid cells whose particles may touch a shape: per row,
// the merged cell spans of the shapes' boxes grown by the small radius.
void body_cell_runs(const hs_grid& grid, std::span<const hs_body_shape> shapes, float small_radius,
                    std::vector<hs_cell_run>& runs);

// A Box2D body's pose and velocity: what a checkpoint keeps of it (Box2D's
// contact cache and joint impulses are not kept, see docs/reliability.md).
struct BodyPose {
  float x, y, angle, vx, vy, omega;
};

class RigidWorld {
 public:
  // At time t0 (the wall groups start where their motion has them then).
  RigidWorld(const Scene& scene, const PhysicsParams& physics, double t0 = 0.0);
  ~RigidWorld();
  RigidWorld(const RigidWorld&) = delete;
  RigidWorld& operator=(const RigidWorld&) = delete;

  std::size_t body_count() const { return free_.size(); }
  // The wall segments where the wall group bodies are now.
  std::vector<hs_wall> walls() const;
  // The free bodies' shapes now, and the contact parameters.
  const std::vector<hs_body_shape>& shapes();
  const hs_body_params& contact_params() const { return params_; }

  // Applies the reactions (HS_BODY_SUM_WORDS words per body, see hs_add_body_forces) to the
  // free bodies, drives the wall groups to their motion at time t_next, and
  // steps Box2D by dt. save() first: restore() undoes the step.
  void advance(std::span<const unsigned int> sums, const std::vector<WallGroup>& groups, double t_next);
  void save();
  void restore();
  // Every body's pose: the free bodies, then the wall groups, then the
  // pointer when there is one. set_poses takes what poses() gave (the
  // pointer set first).
  std::vector<BodyPose> poses() const;
  void set_poses(std::span<const BodyPose> poses);
  // The pointer's radius (0 without one) and the target it follows.
  float pointer_radius() const;
  std::optional<std::array<float, 2>> pointer_target() const { return pointer_target_; }

  // A kinematic disk that follows `target` (at most kPointerSpeed, easing in
  // over kPointerLag), pushing particles and bodies: the demo's mouse. An
  // empty target removes it.
  void set_pointer(std::optional<std::array<float, 2>> target, float radius);
  static constexpr float kPointerSpeed = 3.0f;  // m/s
  static constexpr float kPointerLag = 0.03f;   // s
  std::optional<std::array<float, 2>> pointer() const;

  // The reaction of the last advance() on free body b: force x, y, torque.
  std::array<double, 3> last_reaction(std::size_t b) const { return last_reaction_[b]; }
  std::vector<BodyRecord> records() const;

 private:
  struct GroupBody {
    b2Body* body;
    b2RevoluteJoint* motor;  // rocking groups only
  };

  PhysicsParams physics_;
  hs_body_params params_{};
  std::unique_ptr<b2World> world_;
  b2Body* ground_ = nullptr;
  std::vector<GroupBody> groups_;
  std::vector<WallGroup> wall_groups_;  // their segments and pivots
  std::vector<b2Body*> free_;
  std::vector<BodyShape> free_shapes_;
  std::vector<hs_body_shape> shapes_;
  std::vector<std::array<double, 3>> last_reaction_;
  std::vector<BodyPose> saved_;
  b2Body* pointer_ = nullptr;
  std::optional<std::array<float, 2>> pointer_target_;
};

}  // namespace hetsim
