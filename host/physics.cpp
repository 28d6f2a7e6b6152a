#include "host/physics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "cl/contact.h"
#include "host/errors.h"
#include "host/fluid_reference.h"
#include "host/fluid_sph.h"

namespace hetsim {
namespace {

constexpr double kPi = std::numbers::pi;

double disk_mass(double density, double radius) { return density * kPi * radius * radius; }

// A count in a refusal, from a double: the counts a huge domain or a tiny
// radius asks for exceed any integer type (converting would be undefined
// behaviour).
std::string count_text(double count) {
  char text[64];
  std::snprintf(text, sizeof text, count < 1e15 ? "%.0f" : "%.3g", count);
  return text;
}

std::string format_seconds(double s) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6g s", s);
  return buffer;
}

// Smallest effective mass m_i m_j / (m_i + m_j) over the kinds of contact the
// scene can have (a wall counts as infinitely heavy); +inf when none can occur.
// A fluid's small particles have no contacts (large particles are boundaries
// of the fluid, through its density constraint, not contacts).
double lightest_pair_mass(const Scene& scene, double small_mass, const std::vector<float>& large_mass) {
  double lightest = std::numeric_limits<double>::infinity();
  auto pair = [](double a, double b) { return a * b / (a + b); };
  const bool walls = !scene.walls.empty();
  const bool grains = !scene.small.empty() && !scene.fluid;
  if (grains && scene.small.size() >= 2) lightest = std::min(lightest, small_mass / 2.0);
  if (grains && walls) lightest = std::min(lightest, small_mass);
  if (!large_mass.empty()) {
    std::vector<float> sorted = large_mass;
    std::sort(sorted.begin(), sorted.end());
    if (grains) lightest = std::min(lightest, pair(small_mass, sorted[0]));
    if (sorted.size() >= 2) lightest = std::min(lightest, pair(sorted[0], sorted[1]));
    if (walls) lightest = std::min(lightest, double(sorted[0]));
  }
  return lightest;
}

}  // namespace

double damping_ratio_for_restitution(double e) {
  if (e <= 0.0) return 1.0;  // critically damped: no rebound
  const double log_e = std::log(e);
  return -log_e / std::sqrt(kPi * kPi + log_e * log_e);
}

double discrete_restitution(double zeta, double omega_dt) {
  // Unit mass and stiffness; the gap closes at unit speed. Integrated exactly
  // as the simulator does: symplectic Euler, dashpot speed capped at
  // overlap / dt.
  if (!(omega_dt >= kMinIntegratedOmegaDt) || !std::isfinite(omega_dt))
    throw std::invalid_argument("discrete_restitution: omega_dt " + std::to_string(omega_dt) + " outside [" +
                                std::to_string(kMinIntegratedOmegaDt) + ", inf)");
  const double h = omega_dt, c = 2.0 * zeta;
  double gap = 0.37 * h, v = -1.0;
  bool touched = false;
  // An undamped contact lasts pi / omega; one still unfinished after 50 times
  // that is overdamped and counts as no rebound. At most about 157,000 steps
  // (h >= kMinIntegratedOmegaDt).
  const long long steps = (long long)(50.0 * kPi / h) + 100;
  for (long long i = 0; i < steps; ++i) {
    const double overlap = -gap;
    double f = 0.0;
    if (overlap > 0.0) {
      touched = true;
      const double cap = overlap / h;
      f = overlap - c * std::clamp(v, -cap, cap);
    }
    v += f * h;
    gap += v * h;
    if (touched && gap > 0.0 && v >= 0.0) return v;
    if (touched && gap > 0.0) return 0.0;  // left the contact still approaching: no rebound
  }
  return 0.0;
}

double calibrated_damping_ratio(double restitution, double omega_dt) {
  if (restitution >= 1.0) return 0.0;
  if (restitution <= 0.0) return 1.0;
  if (!(omega_dt >= kMinIntegratedOmegaDt)) {
    // The integration would take ~pi / omega_dt steps per try. Below the
    // floor the discrete error is first order, zeta' = zeta (1 + K omega_dt)
    // (K moves by under 2% from omega_dt = 1e-3 to 1e-4, for e from 0.01 to
    // 0.99), so K is taken at the floor: zeta' is off by about 1e-5
    // relative at most, and tends to the analytic zeta as omega_dt -> 0
    // (with no division by omega_dt).
    const double zeta = damping_ratio_for_restitution(restitution);
    const double at_floor = calibrated_damping_ratio(restitution, kMinIntegratedOmegaDt);
    return zeta + (at_floor - zeta) * (std::max(omega_dt, 0.0) / kMinIntegratedOmegaDt);
  }
  double lo = 0.0, hi = 4.0;  // discrete restitution falls as zeta grows
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (discrete_restitution(mid, omega_dt) > restitution ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

hs_contact_law contact_law(const Material& m) {
  hs_contact_law law{};
  law.stiffness = m.stiffness;
  law.friction = m.friction;
  law.spring = m.tangential == TangentialLaw::spring ? 1 : 0;
  law.tangential_stiffness = float(double(m.stiffness) * m.tangential_stiffness_ratio);
  law.tangential_damping = m.tangential_damping_ratio;
  law.rolling_friction = m.rolling_friction;
  // Ai et al. 2011, eq. 13: k_r = 2.25 k_n mu_r^2 R*^2.
  law.rolling_stiffness = float(2.25 * m.stiffness * double(m.rolling_friction) * m.rolling_friction);
  return law;
}

int large_contact_table_width(const Scene& scene) {
  if (scene.large.empty()) return 0;
  float smallest = scene.large.front().radius, largest = smallest;
  for (const LargeParticle& l : scene.large) {
    smallest = std::min(smallest, l.radius);
    largest = std::max(largest, l.radius);
  }
  // Disks of radius r touch a disk of radius R at most pi (R + r) / r times
  // around it (each takes an angle of at least 2 asin(r / (R + r)) > 2 r / (R + r));
  // one more ring's worth for overlaps, and room for walls and shapes.
  // In double: a ratio of radii can exceed any int.
  const auto ring = [&](float r) { return std::ceil(kPi * (double(largest) + r) / r); };
  const bool small_disks = !scene.small.empty() && !scene.fluid;
  const double width = ring(smallest) + 8.0 + (small_disks ? ring(scene.small_radius) : 0.0);
  if (!(width <= double(kMaxLargeContactTableWidth))) {
    char value[160];
    if (small_disks)
      std::snprintf(value, sizeof value, "large radii %g..%g, small radius %g", double(smallest), double(largest),
                    double(scene.small_radius));
    else
      std::snprintf(value, sizeof value, "large radii %g..%g", double(smallest), double(largest));
    throw SceneError(scene.source, "large", value,
                     "needs contact tables of " + count_text(width) +
                         " entries per large particle (a ring of the smallest disks around the largest), more "
                         "than the " + std::to_string(kMaxLargeContactTableWidth) +
                         " allowed; keep the largest large radius within about 10,000 times the smallest disk's");
  }
  const double entries = width * double(scene.large.size());
  if (entries > double(kMaxLargeContactEntries)) {
    char value[96];
    std::snprintf(value, sizeof value, "%zu large particles of radii %g..%g", scene.large.size(), double(smallest),
                  double(largest));
    throw SceneError(scene.source, "large", value,
                     "needs " + count_text(entries) + " contact-table entries (" +
                         std::to_string(int(width)) + " a particle), more than the " +
                         std::to_string(kMaxLargeContactEntries) +
                         " allowed; use fewer large particles or a narrower range of radii");
  }
  return int(width);
}

PhysicsParams derive_physics(const Scene& scene) {
  PhysicsParams p;
  const double k = scene.material.stiffness;
  const double e = scene.material.restitution;
  const double zeta = damping_ratio_for_restitution(e);
  p.stiffness = float(k);
  p.friction = scene.material.friction;
  p.law = contact_law(scene.material);
  p.damping_ratio = float(zeta);
  p.two_zeta_sqrt_k = float(2.0 * zeta * std::sqrt(k));
  p.gravity = {scene.gravity[0], scene.gravity[1]};
  p.small_radius = scene.small_radius;
  p.small_fluid = scene.fluid.has_value();
  if (scene.neighbour_skin && !neighbour_skin_in_range(*scene.neighbour_skin))  // a scene built in code
    throw SceneError(scene.source, "small.neighbour_skin", std::to_string(*scene.neighbour_skin), kNeighbourSkinRule);
  p.neighbour_skin = scene.fluid ? 0.0f : scene.neighbour_skin.value_or(kDefaultNeighbourSkin) * scene.small_radius;
  p.neighbour_skin_given = scene.neighbour_skin.has_value();
  if (!scene.small.empty()) {
    p.small_mass = float(scene.fluid ? fluid_particle_mass(scene) : disk_mass(scene.small_density, scene.small_radius));
    p.small_inv_mass = 1.0f / p.small_mass;
    p.small_inv_inertia = float(2.0 / (double(p.small_mass) * scene.small_radius * scene.small_radius));
  }
  for (const LargeParticle& l : scene.large) {
    p.large_mass.push_back(float(disk_mass(scene.large_density, l.radius)));
    p.large_inv_mass.push_back(1.0f / p.large_mass.back());
    p.large_inv_inertia.push_back(float(2.0 / (double(p.large_mass.back()) * l.radius * l.radius)));
  }
  p.contacts_per_large = large_contact_table_width(scene);

  // The time step, from the lightest pair.
  const double m_eff = lightest_pair_mass(scene, p.small_mass, p.large_mass);
  const double omega = std::sqrt(k / m_eff);  // 0 when no contact can occur
  p.contact_time = float(kPi / omega);
  // Symplectic Euler on x'' = -w^2 x - 2 zeta w x' is stable for
  // w dt < 2 (sqrt(1 + zeta^2) - zeta).
  p.dt_limit = float(2.0 * (std::sqrt(1.0 + zeta * zeta) - zeta) / omega);
  const bool sph = scene.fluid && scene.fluid->solver == FluidSolver::sph && !scene.small.empty();
  if (sph && scene.dt) {
    // The sound speed bounds the step: one kernel support per step at c.
    const SphConstants c = sph_constants(scene);
    if (double(*scene.dt) > c.h / c.sound_speed)
      throw SceneError(scene.source, "dt", format_seconds(*scene.dt),
                       "above h / c = " + format_seconds(float(c.h / c.sound_speed)) +
                           " for the sph solver's sound speed c = " + std::to_string(c.sound_speed) +
                           " m/s (k = c^2); use dt <= that, or leave it out for the default " +
                           format_seconds(float(c.default_dt)));
  }
  if (scene.dt) {
    p.dt = *scene.dt;
    if (std::isfinite(p.dt_limit) && p.dt > p.dt_limit) {
      throw SceneError(scene.source, "dt", format_seconds(p.dt),
                       "above the stability limit " + format_seconds(p.dt_limit) +
                           " of the stiffest contact (k = " + std::to_string(k) +
                           " N/m on the lightest pair); use dt <= " + format_seconds(p.dt_limit) +
                           " or lower the stiffness (the default dt is " +
                           format_seconds(p.contact_time / kDefaultStepsPerContact) + ")");
    }
  } else if (sph) {
    // The sph solver's step: kSphCourant h at the sound speed (no large
    // particles share a scene with it).
    p.dt = float(sph_constants(scene).default_dt);
  } else if (scene.fluid && !scene.small.empty()) {
    // A fluid's step: the Courant step, or less where large contacts need it.
    const double fluid_dt = fluid_default_dt(scene);
    if (fluid_dt <= 0.0)
      throw SceneError(scene.source, "dt", "",
                       "missing, and nothing moves in this fluid scene (no gravity, no initial speed) to derive "
                       "it from; give dt");
    p.dt = float(std::isfinite(p.contact_time) ? std::min(fluid_dt, double(p.contact_time) / kDefaultStepsPerContact)
                                               : fluid_dt);
  } else {
    if (!std::isfinite(p.contact_time)) {
      throw SceneError(scene.source, "dt", "",
                       "missing, and no contact can occur in this scene to derive it from; give dt");
    }
    p.dt = p.contact_time / kDefaultStepsPerContact;
  }
  p.inv_dt = 1.0f / p.dt;
  p.law.dt = p.dt;
  p.law.inv_dt = p.inv_dt;

  // Damping: the analytic c = 2 zeta sqrt(k m_eff), plus an offset that makes
  // the discrete collision of the lightest pair rebound with exactly e. The
  // offset needed is 2 (zeta' - zeta) sqrt(k m_eff) with (zeta'/zeta - 1)
  // proportional to omega dt, which makes it the same for every pair.
  if (std::isfinite(m_eff) && e > 0.0 && e < 1.0) {
    const double calibrated = calibrated_damping_ratio(e, omega * p.dt);
    p.damping_offset = float(2.0 * (calibrated - zeta) * std::sqrt(k * m_eff));
  }
  if (!scene.small.empty()) {
    p.damping_small_pair =
        hs_pair_damping(p.two_zeta_sqrt_k, p.damping_offset, p.small_inv_mass, p.small_inv_mass);
    p.damping_small_wall = hs_pair_damping(p.two_zeta_sqrt_k, p.damping_offset, p.small_inv_mass, 0.0f);
  }
  for (const float inv : p.large_inv_mass) {
    p.damping_large_small.push_back(
        scene.small.empty() ? 0.0f : hs_pair_damping(p.two_zeta_sqrt_k, p.damping_offset, inv, p.small_inv_mass));
    p.damping_large_wall.push_back(hs_pair_damping(p.two_zeta_sqrt_k, p.damping_offset, inv, 0.0f));
  }
  return p;
}

std::array<float, 2> wall_pivot(const WallGroup& group) {
  return group.motion ? group.motion->pivot : std::array<float, 2>{0.0f, 0.0f};
}

WallPose wall_pose(const WallGroup& group, double t) {
  const std::array<float, 2> pivot = wall_pivot(group);
  WallPose pose{pivot[0], pivot[1], 0.0, 0.0, 0.0, 0.0};
  if (!group.motion) return pose;
  const WallMotion& m = *group.motion;
  double s = 0.0, ds = 0.0;  // sin(2 pi t / T + phase) and its time derivative
  if (m.period > 0.0f) {
    const double w = 2.0 * kPi / m.period;
    s = std::sin(w * t + m.phase);
    ds = w * std::cos(w * t + m.phase);
  }
  pose.angle = m.angular_velocity * t + m.rotation_amplitude * s;
  pose.omega = m.angular_velocity + m.rotation_amplitude * ds;
  pose.x += m.velocity[0] * t + m.translation_amplitude[0] * s;
  pose.y += m.velocity[1] * t + m.translation_amplitude[1] * s;
  pose.vx = m.velocity[0] + m.translation_amplitude[0] * ds;
  pose.vy = m.velocity[1] + m.translation_amplitude[1] * ds;
  return pose;
}

void place_walls(const WallGroup& group, const WallPose& pose, std::vector<hs_wall>& walls) {
  const std::array<float, 2> pivot = wall_pivot(group);
  const double c = std::cos(pose.angle), sn = std::sin(pose.angle);
  auto place = [&](const std::array<float, 2>& q, float& x, float& y) {
    const double dx = q[0] - pivot[0], dy = q[1] - pivot[1];
    x = float(pose.x + c * dx - sn * dy);
    y = float(pose.y + sn * dx + c * dy);
  };
  for (const Segment& s : group.segments) {
    hs_wall w{};
    place(s.a, w.ax, w.ay);
    place(s.b, w.bx, w.by);
    const float ex = w.bx - w.ax, ey = w.by - w.ay;
    w.inv_length2 = 1.0f / (ex * ex + ey * ey);
    w.vx = float(pose.vx);
    w.vy = float(pose.vy);
    w.angular_velocity = float(pose.omega);
    w.pivot_x = float(pose.x);
    w.pivot_y = float(pose.y);
    walls.push_back(w);
  }
}

std::vector<hs_wall> walls_at(const Scene& scene, double t) {
  std::vector<hs_wall> walls;
  for (const WallGroup& group : scene.walls) place_walls(group, wall_pose(group, t), walls);
  return walls;
}

hs_grid grid_over_domain(const Scene& scene, double cell, long long max_cells, const std::string& cells_named) {
  hs_grid g{};
  g.origin_x = scene.domain_min[0];
  g.origin_y = scene.domain_min[1];
  g.inv_cell_size = float(1.0 / cell);
  // One spare cell so a particle just inside the domain's max edge never
  // rounds onto the grid's edge.
  const double nx = std::floor((double(scene.domain_max[0]) - scene.domain_min[0]) / cell) + 1.0;
  const double ny = std::floor((double(scene.domain_max[1]) - scene.domain_min[1]) / cell) + 1.0;
  if (nx * ny > double(max_cells)) {
    char value[128];
    std::snprintf(value, sizeof value, "[%g, %g]..[%g, %g]", scene.domain_min[0], scene.domain_min[1],
                  scene.domain_max[0], scene.domain_max[1]);
    throw SceneError(scene.source, "domain", value,
                     "needs " + count_text(nx * ny) + " " + cells_named + ", more than the " +
                         std::to_string(max_cells) + " allowed; shrink the domain to the region particles can reach");
  }
  g.nx = int(nx);
  g.ny = int(ny);
  return g;
}

hs_grid make_small_grid(const Scene& scene, long long max_cells) {
  if (scene.small.empty()) {  // one cell of unit size: nothing is binned
    hs_grid g{};
    g.origin_x = scene.domain_min[0];
    g.origin_y = scene.domain_min[1];
    g.inv_cell_size = 1.0f;
    g.nx = g.ny = 1;
    return g;
  }
  const double cell = 2.0 * double(scene.small_radius);
  return grid_over_domain(scene, cell, max_cells,
                          "grid cells of size " + std::to_string(cell) + " (the small diameter)");
}

hs_small_params small_params(const PhysicsParams& physics, const hs_grid& grid, int count,
                             int wall_count) {
  hs_small_params p{};
  p.grid = grid;
  p.radius = physics.small_radius;
  p.inv_mass = physics.small_inv_mass;
  p.inv_inertia = physics.small_inv_inertia;
  p.stiffness = physics.stiffness;
  p.damping_pair = physics.damping_small_pair;
  p.damping_wall = physics.damping_small_wall;
  p.friction = physics.friction;
  p.dt = physics.dt;
  p.inv_dt = physics.inv_dt;
  p.law = physics.law;
  p.gravity_x = physics.gravity.x;
  p.gravity_y = physics.gravity.y;
  p.count = count;
  p.wall_count = wall_count;
  if (physics.neighbour_skin > 0.0f) {
    p.list_reach = 2.0f * physics.small_radius + physics.neighbour_skin;
    p.list_drift2 = neighbour_list_drift2(physics);
  }
  return p;
}

}  // namespace hetsim
