#include "hetsim/simulation.h"

#include <algorithm>

#include <cmath>

#include "hetsim/checkpoint.h"
#include "host/cl_runtime.h"
#include "host/cl_fluid_pipeline.h"
#include "host/cl_small_pipeline.h"
#include "host/errors.h"
#include "host/fluid_reference.h"
#include "host/fluid_sph.h"
#include "scheduler/parallel.h"
#include "scheduler/stepper.h"

namespace hetsim {
struct Simulation::Engine {
  explicit Engine(int threads) : pool(threads) {}
  parallel::WorkerPool pool;
  std::unique_ptr<Stepper> stepper;
  // fluid_relative_density's solver, made at its first call: its setup
  // (the boundary tables) costs more than the density itself.
  std::unique_ptr<PbfSolver> pbf_density;
  std::unique_ptr<SphSolver> sph_density;
};

Simulation::Simulation(Scene scene, SimulationOptions options)
    : scene_(std::move(scene)), options_(std::move(options)), physics_(derive_physics(scene_)) {
  small_grid_ = make_small_grid(scene_);  // also validates the domain against the grid size
  if (options_.threads < 0) throw Error("threads must be >= 0 (0 = all cores), got " + std::to_string(options_.threads));
  engine_ = std::make_unique<Engine>(options_.threads);
  if (options_.sort != SortMode::off && options_.mode != Mode::cpu && options_.mode != Mode::hetero)
    throw Error(std::string("Z-order sorting runs on the CPU threads of the hetero and cpu modes, not in mode ") +
                mode_name(options_.mode) + "; use --sort off");
  if (scene_.fluid) {
    if (scene_.fluid->solver == FluidSolver::sph && !scene_.large.empty())  // a Scene built in code
      throw Error(scene_.source + ": small.fluid.solver \"sph\" does not couple with large particles yet (" +
                  std::to_string(scene_.large.size()) + " in this scene); use \"pbf\" for coupling");
    if (scene_.fluid->solver == FluidSolver::sph && !scene_.bodies.empty())  // a Scene built in code
      throw Error(scene_.source + ": small.fluid.solver \"sph\" does not couple with rigid bodies (" +
                  std::to_string(scene_.bodies.size()) + " in this scene); use \"pbf\" for coupling");
    if (options_.mode == Mode::gpu || options_.mode == Mode::hetero) {
      const DeviceInfo device = select_device(options_.device);
      check_fluid_device_memory(scene_, physics_, device);
      engine_->stepper = make_fluid_device_stepper(scene_, physics_, device, options_.mode == Mode::hetero,
                                                   options_.shared_memory ? MemoryMode::shared : MemoryMode::copy,
                                                   options_.sort);
    } else {
      engine_->stepper = make_fluid_stepper(scene_, physics_, options_.mode == Mode::cpu, options_.sort);
    }
  } else {
    switch (options_.mode) {
      case Mode::hetero: {
        const DeviceInfo device = select_device(options_.device);
        check_device_memory(scene_, device);
        engine_->stepper = make_hetero_stepper(scene_, physics_, device,
                                       options_.shared_memory ? MemoryMode::shared : MemoryMode::copy, options_.sort);
        break;
      }
      case Mode::gpu: {
        const DeviceInfo device = select_device(options_.device);
        check_device_memory(scene_, device);
        engine_->stepper = make_gpu_stepper(scene_, physics_, device);
        break;
      }
      case Mode::cpu: engine_->stepper = make_cpu_stepper(scene_, physics_, options_.sort); break;
      case Mode::reference: engine_->stepper = make_reference_stepper(scene_, physics_); break;
    }
  }
  if (!scene_.bodies.empty()) rigid_ = std::make_unique<RigidWorld>(scene_, physics_);
  scene_identity_ = hetsim::scene_identity(scene_, physics_);
}

Simulation::~Simulation() = default;
Simulation::Simulation(Simulation&&) noexcept = default;
Simulation& Simulation::operator=(Simulation&&) noexcept = default;

std::string Simulation::description() const { return engine_->stepper->description(); }

void Simulation::set_pointer(std::optional<std::array<float, 2>> target, float radius) {
  if (!target && !rigid_) return;
  if (!(radius > 0.0f)) throw Error("the pointer's radius must be > 0, got " + std::to_string(radius));
  if (!rigid_) rigid_ = std::make_unique<RigidWorld>(scene_, physics_, time());
  rigid_->set_pointer(target, radius);
}

std::optional<std::array<float, 2>> Simulation::pointer() const { return rigid_ ? rigid_->pointer() : std::nullopt; }

void Simulation::drag_large(int id, std::optional<std::array<float, 2>> target) {
  if (!target) {
    dragged_ = -1;
    return;
  }
  if (id < 0 || std::size_t(id) >= scene_.large.size())
    throw Error("no large particle with id " + std::to_string(id) + " (the scene has " +
                std::to_string(scene_.large.size()) + ")");
  dragged_ = id;
  drag_target_ = *target;
}

int Simulation::large_particle_at(std::array<float, 2> point, float slack) {
  int best = -1;
  float best_d = 0.0f;
  for (const ParticleRecord& p : particles()) {
    if (p.group != Group::large) continue;
    const float d = std::hypot(p.x - point[0], p.y - point[1]);
    if (d <= p.radius + slack && (best < 0 || d < best_d)) {
      best = p.id;
      best_d = d;
    }
  }
  return best;
}

void Simulation::step() {
  if (dragged_ >= 0) {
    const hs_float2 x = engine_->stepper->large_position(std::size_t(dragged_));
    hs_float2 v{(drag_target_[0] - x.x) / kDragLag, (drag_target_[1] - x.y) / kDragLag};
    const float speed = std::hypot(v.x, v.y);
    if (speed > kDragSpeed) v = v * (kDragSpeed / speed);
    engine_->stepper->set_large_velocity(std::size_t(dragged_), v);
    snapshot_step_ = -1;
  }
  StepContext context;
  context.step = steps_;
  context.time = time();
  if (!rigid_) {
    context.walls = walls_at(scene_, context.time);
    engine_->pool.execute([&] { engine_->stepper->step(context); });
    ++steps_;
    return;
  }
  context.walls = rigid_->walls();
  context.body_count = rigid_->body_count();
  body_sums_.assign(HS_BODY_SUM_WORDS * context.body_count, 0u);
  const std::vector<hs_body_shape>& shapes = rigid_->shapes();
  body_cell_runs(small_grid_, shapes, scene_.small.empty() ? 0.0f : scene_.small_radius, body_runs_);
  hs_body_params contact = rigid_->contact_params();
  contact.shape_count = int(shapes.size());  // the pointer too
  context.bodies = BodyContacts{shapes, contact, body_sums_.data(), body_runs_};
  const double t_next = double(steps_ + 1) * double(physics_.dt);
  rigid_->save();
  context.advance_bodies = [&] { rigid_->advance(body_sums_, scene_.walls, t_next); };
  try {
    engine_->pool.execute([&] { engine_->stepper->step(context); });
  } catch (...) {
    rigid_->restore();  // the last good state, bodies included
    throw;
  }
  ++steps_;
}

std::vector<BodyRecord> Simulation::bodies() const { return rigid_ ? rigid_->records() : std::vector<BodyRecord>{}; }

std::vector<float> Simulation::fluid_relative_density() {
  if (!scene_.fluid) return {};
  SmallState small;
  LargeState large;
  engine_->stepper->read_state(small, large);
  const std::vector<hs_wall> walls = walls_now();
  std::vector<float> by_slot, by_id(small.position.size());
  // Each solver's own density and rest density: sph's rho_i / rho0' with
  // its near-density's table and wall gap, pbf's constraint density.
  if (scene_.fluid->solver == FluidSolver::sph) {
    if (!engine_->sph_density) engine_->sph_density = std::make_unique<SphSolver>(scene_, physics_);
    engine_->sph_density->relative_density(small, walls, by_slot);
  } else {
    if (!engine_->pbf_density) engine_->pbf_density = std::make_unique<PbfSolver>(scene_, physics_);
    engine_->pbf_density->relative_density(small, walls, by_slot);
  }
  for (std::size_t s = 0; s < by_slot.size(); ++s) by_id[std::size_t(small.id[s])] = by_slot[s];
  return by_id;
}

std::vector<hs_wall> Simulation::walls_now() const { return rigid_ ? rigid_->walls() : walls_at(scene_, time()); }

std::array<double, 3> Simulation::body_reaction(std::size_t b) const {
  if (!rigid_ || b >= rigid_->body_count())
    throw Error("no body " + std::to_string(b) + " (the scene has " + std::to_string(scene_.bodies.size()) + ")");
  return rigid_->last_reaction(b);
}

void Simulation::refresh_snapshot() {
  if (snapshot_step_ == steps_) return;
  SmallState small;
  LargeState large;
  engine_->stepper->read_state(small, large);
  snapshot_.assign(small.position.size() + large.position.size(), ParticleRecord{});
  for (std::size_t s = 0; s < small.position.size(); ++s) {
    const int id = small.id[s];
    snapshot_[std::size_t(id)] = {Group::small,         id,
                                  small.position[s].x,  small.position[s].y,
                                  small.velocity[s].x,  small.velocity[s].y,
                                  scene_.small_radius,  small.angle[s],
                                  small.angular_velocity[s]};
  }
  const std::size_t base = small.position.size();
  for (std::size_t i = 0; i < large.position.size(); ++i) {
    snapshot_[base + i] = {Group::large,        int(i),           large.position[i].x,
                           large.position[i].y, large.velocity[i].x, large.velocity[i].y,
                           large.radius[i],     large.angle[i],      large.angular_velocity[i]};
  }
  snapshot_step_ = steps_;
}

const std::vector<ParticleRecord>& Simulation::particles() {
  refresh_snapshot();
  return snapshot_;
}

ParticleRecord Simulation::small_particle(int id) {
  if (id < 0 || std::size_t(id) >= scene_.small.size())
    throw Error("no small particle with id " + std::to_string(id) + " (the scene has " +
                std::to_string(scene_.small.size()) + ")");
  return particles()[std::size_t(id)];
}

ParticleRecord Simulation::large_particle(int id) {
  if (id < 0 || std::size_t(id) >= scene_.large.size())
    throw Error("no large particle with id " + std::to_string(id) + " (the scene has " +
                std::to_string(scene_.large.size()) + ")");
  return particles()[scene_.small.size() + std::size_t(id)];
}

std::vector<std::int32_t> Simulation::small_slot_ids() {
  SmallState small;
  LargeState large;
  engine_->stepper->read_state(small, large);
  return small.id;
}

namespace {

// Both shares of the kinetic energy in one pass, each summed in id order.
struct EnergyShares {
  double translation = 0.0, rotation = 0.0;
};

EnergyShares energy_shares(const std::vector<ParticleRecord>& particles, const PhysicsParams& physics) {
  EnergyShares e;
  for (const ParticleRecord& p : particles) {
    const double m = p.group == Group::small ? physics.small_mass : physics.large_mass[std::size_t(p.id)];
    const double inertia = 0.5 * m * double(p.radius) * p.radius;  // a disk's, m r^2 / 2
    e.translation += 0.5 * m * (double(p.vx) * p.vx + double(p.vy) * p.vy);
    e.rotation += 0.5 * inertia * double(p.angular_velocity) * p.angular_velocity;
  }
  return e;
}

}  // namespace

double Simulation::kinetic_energy() {
  const EnergyShares e = energy_shares(particles(), physics_);
  return e.translation + e.rotation;
}

double Simulation::rotational_energy() { return energy_shares(particles(), physics_).rotation; }

std::array<double, 2> Simulation::momentum() {
  std::array<double, 2> m{0.0, 0.0};
  for (const ParticleRecord& p : particles()) {
    const double mass = p.group == Group::small ? physics_.small_mass : physics_.large_mass[std::size_t(p.id)];
    m[0] += mass * p.vx;
    m[1] += mass * p.vy;
  }
  return m;
}

void Simulation::set_wall_motion(std::size_t group, const WallMotion& motion) {
  if (group >= scene_.walls.size())
    throw Error("no wall group " + std::to_string(group) + " (the scene has " + std::to_string(scene_.walls.size()) + ")");
  scene_.walls[group].motion = motion;
}

Scene Simulation::scene_now() {
  Scene s = scene_;
  const double t = time();
  for (WallGroup& g : s.walls) {
    if (!g.motion) continue;
    WallMotion& m = *g.motion;
    if (m.period > 0.0f) m.phase = float(std::fmod(double(m.phase) + 2.0 * M_PI * t / m.period, 2.0 * M_PI));
  }
  const std::vector<BodyRecord> now = bodies();
  for (std::size_t b = 0; b < now.size(); ++b) {
    s.bodies[b].position = now[b].position;
    s.bodies[b].angle = now[b].angle;
    s.bodies[b].velocity = now[b].velocity;
    s.bodies[b].angular_velocity = now[b].angular_velocity;
  }
  for (const ParticleRecord& p : particles()) {
    if (p.group == Group::small) s.small[std::size_t(p.id)] = {p.x, p.y, p.vx, p.vy};
    else s.large[std::size_t(p.id)] = {p.x, p.y, p.vx, p.vy, p.radius};
  }
  s.dt = physics_.dt;
  return s;
}

SimulationState Simulation::state() {
  SimulationState s;
  s.step = steps_;
  s.time = time();
  engine_->stepper->read_state(s.small, s.large);
  s.large.radius.clear();
  // Past a row's end, a table holds what an earlier step left there: the
  // state is the rows as they read.
  clear_past_row_ends(s.small.contacts, HS_SMALL_CONTACTS);
  clear_past_row_ends(s.large.contacts, std::size_t(physics_.contacts_per_large));
  s.pending_order = engine_->stepper->pending_order();
  for (const WallGroup& g : scene_.walls) s.wall_motions.push_back(g.motion);
  s.rigid = rigid_ != nullptr;
  if (rigid_) {
    s.body_poses = rigid_->poses();
    s.pointer_radius = rigid_->pointer_radius();
    if (const auto target = rigid_->pointer_target()) s.pointer_target = *target;
  }
  s.dragged = dragged_;
  s.drag_target = drag_target_;
  return s;
}

void Simulation::restore(const SimulationState& state) {
  const std::size_t small = scene_.small.size(), large = scene_.large.size();
  const auto mismatch = [](const std::string& what, std::size_t got, std::size_t want) {
    return Error("it holds " + std::to_string(got) + " " + what + ", the scene " + std::to_string(want));
  };
  if (state.small.position.size() != small || state.small.velocity.size() != small || state.small.id.size() != small)
    throw mismatch("small particles", state.small.position.size(), small);
  if (state.large.position.size() != large || state.large.velocity.size() != large)
    throw mismatch("large particles", state.large.position.size(), large);
  if (state.small.angle.size() != small || state.small.angular_velocity.size() != small ||
      state.small.contacts.size() != small * HS_SMALL_CONTACTS)
    throw mismatch("small spins and contact rows", state.small.contacts.size(), small * HS_SMALL_CONTACTS);
  const std::size_t large_rows = large * std::size_t(physics_.contacts_per_large);
  if (state.large.angle.size() != large || state.large.angular_velocity.size() != large ||
      state.large.contacts.size() != large_rows)
    throw mismatch("large spins and contact rows", state.large.contacts.size(), large_rows);
  std::vector<char> seen(small, 0);
  for (const std::int32_t id : state.small.id) {
    if (id < 0 || std::size_t(id) >= small || seen[std::size_t(id)])
      throw Error("its small particles' ids are not a permutation of 0.." + std::to_string(small) + " (id " +
                  std::to_string(id) + ")");
    seen[std::size_t(id)] = 1;
  }
  if (!state.pending_order.empty()) {
    std::fill(seen.begin(), seen.end(), 0);
    for (const std::uint32_t slot : state.pending_order) {
      if (slot >= small || seen[slot] || state.pending_order.size() != small)
        throw Error("its pending Z order is not a permutation of the " + std::to_string(small) + " slots");
      seen[slot] = 1;
    }
  }
  if (state.wall_motions.size() != scene_.walls.size())
    throw mismatch("wall groups", state.wall_motions.size(), scene_.walls.size());
  if (!scene_.bodies.empty() && !state.rigid) throw Error("it holds no rigid bodies, the scene has " +
                                                          std::to_string(scene_.bodies.size()));
  const std::size_t poses = state.rigid ? scene_.bodies.size() + scene_.walls.size() + (state.pointer_radius > 0.0f) : 0;
  if (state.body_poses.size() != poses) throw mismatch("body poses", state.body_poses.size(), poses);
  if (state.dragged < -1 || (state.dragged >= 0 && std::size_t(state.dragged) >= large))
    throw Error("it drags large particle " + std::to_string(state.dragged) + ", the scene has " + std::to_string(large));
  if (state.time != double(state.step) * double(physics_.dt))
    throw Error("its time " + std::to_string(state.time) + " s is not step " + std::to_string(state.step) + " * dt");

  steps_ = state.step;
  for (std::size_t g = 0; g < scene_.walls.size(); ++g) scene_.walls[g].motion = state.wall_motions[g];
  LargeState large_state = state.large;
  large_state.radius = initial_large_state(scene_).radius;
  engine_->stepper->load_state(state.small, std::move(large_state), state.pending_order);
  if (state.rigid) {
    if (!rigid_) rigid_ = std::make_unique<RigidWorld>(scene_, physics_, time());
    if (state.pointer_radius > 0.0f) rigid_->set_pointer(state.pointer_target, state.pointer_radius);
    else rigid_->set_pointer(std::nullopt, 1.0f);
    rigid_->set_poses(state.body_poses);
  } else {
    rigid_.reset();
  }
  dragged_ = state.dragged;
  drag_target_ = state.drag_target;
  snapshot_step_ = -1;
}

OutsideReport Simulation::outside() const { return engine_->stepper->last_outside(); }
const StepProfile& Simulation::last_profile() const { return engine_->stepper->last_profile(); }
long long Simulation::neighbour_list_builds() const { return engine_->stepper->neighbour_list_builds(); }
long long Simulation::large_list_builds() const { return engine_->stepper->large_list_builds(); }

}  // namespace hetsim
