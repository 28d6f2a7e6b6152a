// The peer a user would otherwise reach for: the same circles as Box2D 2.4
// bodies (Debian's libbox2d), in the same rocking tank, continuous
// collision off, stepped at Box2D's usual 1/60 s with 8 velocity and 3
// position iterations. With `scale` != 1 every length (and gravity) is
// multiplied by it: the same motion in Box2D's working range (its fixed
// tolerances, a 5 mm linear slop and 10 cm broadphase margins, are meant
// for bodies of 0.1 to 10 m; at 5 mm each fattened box overlaps hundreds of
// others).
#pragma once

#include <box2d/box2d.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include "apps/output.h"
#include "host/physics.h"
#include "host/scene.h"

namespace hetsim::bench {

// Box2D's step, and the steps before its timed ones: the timed steps begin
// this far into the motion, which the suite times Hetsim from too.
inline constexpr float kBox2dDt = 1.0f / 60.0f;
inline constexpr int kBox2dWarmup = 3;

struct PeerResult {
  Percentiles ms;    // per Box2D step
  double dt = 0.0;   // Box2D's step
  std::size_t bodies = 0;
};

inline PeerResult measure_box2d_peer(const Scene& scene, int warmup, int steps, float scale = 1.0f) {
  constexpr float kDt = kBox2dDt;
  b2World world(b2Vec2(scene.gravity[0] * scale, scene.gravity[1] * scale));
  world.SetContinuousPhysics(false);
  // The wall groups, each a kinematic body at its pivot with its segments as edges.
  std::vector<std::pair<b2Body*, const WallGroup*>> groups;
  for (const WallGroup& group : scene.walls) {
    const std::array<float, 2> pivot = wall_pivot(group);
    b2BodyDef def;
    def.type = b2_kinematicBody;
    def.position.Set(pivot[0] * scale, pivot[1] * scale);
    b2Body* body = world.CreateBody(&def);
    for (const Segment& s : group.segments) {
      b2EdgeShape edge;
      edge.SetTwoSided(scale * b2Vec2(s.a[0] - pivot[0], s.a[1] - pivot[1]),
                       scale * b2Vec2(s.b[0] - pivot[0], s.b[1] - pivot[1]));
      body->CreateFixture(&edge, 0.0f);
    }
    groups.emplace_back(body, &group);
  }
  auto add_circle = [&](float x, float y, float vx, float vy, float r, float density) {
    b2BodyDef def;
    def.type = b2_dynamicBody;
    def.position.Set(x * scale, y * scale);
    def.linearVelocity.Set(vx * scale, vy * scale);
    b2Body* body = world.CreateBody(&def);
    b2CircleShape circle;
    circle.m_radius = r * scale;
    b2FixtureDef fixture;
    fixture.shape = &circle;
    fixture.density = density;
    fixture.friction = scene.material.friction;
    fixture.restitution = scene.material.restitution;
    body->CreateFixture(&fixture);
  };
  for (const SmallParticle& p : scene.small) add_circle(p.x, p.y, p.vx, p.vy, scene.small_radius, scene.small_density);
  for (const LargeParticle& p : scene.large) add_circle(p.x, p.y, p.vx, p.vy, p.radius, scene.large_density);
  std::vector<double> ms;
  for (int i = 0; i < warmup + steps; ++i) {
    const double t_next = double(i + 1) * kDt;
    for (auto& [body, group] : groups) {  // drive each group to its pose at the end of the step
      if (!group->motion) continue;
      const WallPose target = wall_pose(*group, t_next);
      body->SetAngularVelocity(float((target.angle - double(body->GetAngle())) / kDt));
      const b2Vec2 p = body->GetPosition();
      body->SetLinearVelocity(b2Vec2(float((target.x * scale - p.x) / kDt), float((target.y * scale - p.y) / kDt)));
    }
    const auto start = std::chrono::steady_clock::now();
    world.Step(kDt, 8, 3);
    if (i >= warmup) ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  return {percentiles(ms), kDt, scene.small.size() + scene.large.size()};
}

}  // namespace hetsim::bench
