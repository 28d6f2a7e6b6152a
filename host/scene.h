// A scene: everything needed to start a run, as read from a JSON file
// (format: docs/scenes.md). Fills are expanded at load time, so a Scene holds
// explicit particle lists only; particle ids are indices into those lists.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace hetsim {

// The tangential contact law (docs/physics.md, "Contact law").
enum class TangentialLaw {
  spring,   // Cundall-Strack spring with history, rotating disks (the default)
  viscous,  // a dashpot capped at mu |F_n|, disks that do not rotate (before 0.17)
};

// The small grains' neighbour-list skin, in small radii, where the scene
// gives none and the mode uses lists (docs/performance.md, "Neighbour lists").
inline constexpr float kDefaultNeighbourSkin = 0.4f;
// Its range: at most a small diameter (a list's search spans 5x5 cells of
// one diameter), and thick enough that the drift check's margin (a tenth
// of the skin) stays far above rounding.
inline constexpr float kMinNeighbourSkin = 0.001f, kMaxNeighbourSkin = 2.0f;
inline constexpr const char* kNeighbourSkinRule = "must be 0 (no neighbour lists) or in [0.001, 2] (small radii)";
inline bool neighbour_skin_in_range(double skin) {
  return skin == 0.0 || (skin >= kMinNeighbourSkin && skin <= kMaxNeighbourSkin);
}

struct Material {
  float stiffness = 0.0f;    // k, N/m: spring constant of every contact
  float restitution = 0.0f;  // e in [0, 1]: binary-collision restitution
  float friction = 0.0f;     // mu >= 0: Coulomb limit of the tangential force
  TangentialLaw tangential = TangentialLaw::spring;
  float tangential_stiffness_ratio = 2.0f / 7.0f;  // k_t / k_n
  float tangential_damping_ratio = 0.5f;           // c_t / c_n
  float rolling_friction = 0.0f;                   // mu_r >= 0 (0: none)
};

// Rigid motion of a wall group, evaluated at time t (seconds):
//   offset(t) = velocity * t + translation_amplitude * sin(2 pi t / period + phase)
//   angle(t)  = angular_velocity * t + rotation_amplitude * sin(2 pi t / period + phase)
// Points rotate by angle(t) about pivot, then move by offset(t).
struct WallMotion {
  std::array<float, 2> pivot{0.0f, 0.0f};
  std::array<float, 2> velocity{0.0f, 0.0f};               // m/s
  float angular_velocity = 0.0f;                           // rad/s
  std::array<float, 2> translation_amplitude{0.0f, 0.0f};  // m
  float rotation_amplitude = 0.0f;                         // rad
  float period = 0.0f;                                     // s; 0 when nothing oscillates
  float phase = 0.0f;                                      // rad
};

struct Segment {
  std::array<float, 2> a{}, b{};
};

// Segments that move together (a tank is one group of four).
struct WallGroup {
  std::vector<Segment> segments;
  std::optional<WallMotion> motion;  // empty: static
};

struct SmallParticle {
  float x, y, vx, vy;
};

struct LargeParticle {
  float x, y, vx, vy, radius;
};

// A free rigid body, simulated by Box2D: one convex shape, a box or a polygon
// (kept as its vertices, counter-clockwise, in the body's frame) or a circle.
enum class BodyShape { box, polygon, circle };
const char* body_shape_name(BodyShape shape);

struct RigidBody {
  BodyShape shape = BodyShape::box;
  std::vector<std::array<float, 2>> vertices;  // box and polygon, body frame, CCW
  float radius = 0.0f;                         // circle
  std::array<float, 2> position{0.0f, 0.0f};   // of the body's origin
  float angle = 0.0f;                          // rad
  std::array<float, 2> velocity{0.0f, 0.0f};
  float angular_velocity = 0.0f;  // rad/s
  float density = 0.0f;           // areal, kg/m^2
  float friction = 0.0f;          // between bodies and against walls, in Box2D
  float restitution = 0.0f;       // likewise
};

// The small particles as a liquid instead of grains (docs/scenes.md,
// "small.fluid"; docs/physics.md, "The fluid").
enum class FluidSolver {
  pbf,  // position-based fluids (Macklin & Mueller 2013)
  sph,  // force-based, weakly compressible SPH (the GPU SPH reference's formulation)
};
const char* fluid_solver_name(FluidSolver solver);

struct FluidMaterial {
  FluidSolver solver = FluidSolver::pbf;
  float rest_density = 0.0f;  // rho0, areal kg/m^2 (default: small.density)
  float smoothing = 2.0f;     // h as a multiple of the particle spacing 2 r
  int iterations = 4;         // solver iterations per step
  float viscosity = 0.01f;    // pbf: XSPH coefficient c; sph: alpha, mu = alpha c / h; in [0, 1]
  float relaxation = 0.01f;   // pbf: PBF's epsilon, in units of 1 / spacing^2
  // sph: k of P = k (rho - rho0) and k_near of P_near = k_near rho_near,
  // m^2/s^2; empty: derived from the sound speed (host/fluid_sph.h).
  std::optional<float> pressure_stiffness, near_pressure_stiffness;
};
// The sph solver's default viscosity alpha (the pbf default is above).
inline constexpr float kSphDefaultViscosity = 0.3f;

struct Scene {
  std::string source;  // file name used in messages ("<string>" when parsed from text)
  std::array<float, 2> domain_min{}, domain_max{};
  std::array<float, 2> gravity{0.0f, 0.0f};
  std::optional<float> dt;  // empty: derived from the contact duration (docs/physics.md)
  Material material;
  std::vector<WallGroup> walls;

  float small_radius = 0.0f;   // shared by every small particle; 0 when there are none
  float small_density = 0.0f;  // areal density, kg/m^2
  std::optional<FluidMaterial> fluid;  // empty: the small particles are grains
  // Grains' neighbour lists (cl/neighbours.h): the skin in small radii; 0:
  // none, the grid is searched every step. Empty: each mode takes what
  // measured fastest (physics.h). The results are the same bits.
  std::optional<float> neighbour_skin;
  std::vector<SmallParticle> small;

  float large_density = 0.0f;
  std::vector<LargeParticle> large;

  std::vector<RigidBody> bodies;  // with any, wall groups become Box2D bodies too
};

// Reads and validates a scene. Throws SceneError naming the file, the field
// and the value for any bad input; nothing is returned half-built.
Scene load_scene(const std::string& path);
// The file's text. Throws SceneError naming the file when it cannot be read.
std::string read_scene_file(const std::string& path);
Scene parse_scene(const std::string& json_text, const std::string& source_name);

}  // namespace hetsim
