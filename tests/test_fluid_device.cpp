// The fluid on the device (host/cl_fluid_pipeline.h, scheduler/fluid_device_step.cpp):
// the gpu and hetero modes give the reference's bits on the fluid scenes,
// whatever the thread count and memory mode; a blow-up on the device keeps
// the last good state; what is still refused says so.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "cl/fluid.h"
#include "host/cl_fluid_pipeline.h"
#include "host/cl_runtime.h"
#include "host/cl_small_pipeline.h"
#include "host/errors.h"
#include "host/fluid_reference.h"
#include "host/fluid_sph.h"
#include "host/physics.h"
#include "host/reference.h"
#include "tests/fluid_kernel_inputs.h"
#include "tests/test_cl_support.h"
#include "tests/test_support.h"

namespace hetsim {
namespace {

std::string scene_path(const std::string& name) { return std::string(HETSIM_SOURCE_DIR) + "/scenes/" + name; }

// Every mode against the reference: gpu, hetero shared and copy, cpu, at
// several thread counts.
void expect_every_mode_matches(const Scene& scene, int steps) {
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = test::run(reference, steps);
  {
    Simulation sim(scene, {Mode::gpu, ""});
    EXPECT_EQ(test::first_difference(test::run(sim, steps), expected), "") << "gpu";
  }
  for (int threads : {1, 2}) {
    for (bool shared : {true, false}) {
      Simulation sim(scene, {Mode::hetero, "", threads, shared});
      EXPECT_EQ(test::first_difference(test::run(sim, steps), expected), "")
          << "hetero " << (shared ? "shared" : "copy") << ", " << threads << " threads";
    }
    Simulation cpu(scene, {Mode::cpu, "", threads});
    EXPECT_EQ(test::first_difference(test::run(cpu, steps), expected), "") << "cpu, " << threads << " threads";
  }
}

TEST(FluidDevice, EveryModeGivesTheReferenceBitsOnTheDamBreak) {
  expect_every_mode_matches(load_scene(scene_path("dam_break.json")), 60);
}

TEST(FluidDevice, EveryModeGivesTheReferenceBitsOnTheHydrostaticColumn) {
  expect_every_mode_matches(load_scene(scene_path("hydrostatic.json")), 40);
}

// A small random fluid: a jittered block with random velocities in a box
// whose walls move (a rocking tank), some particles near the walls.
Scene random_fluid_in_a_rocking_tank(FluidSolver solver, float viscosity, unsigned seed) {
  Scene s = test::empty_scene();
  s.small_radius = 0.005f;
  s.fluid = FluidMaterial{};
  s.fluid->solver = solver;
  s.fluid->rest_density = 1000.0f;
  s.fluid->viscosity = viscosity;
  s.gravity = {0.0f, -9.81f};
  s.domain_min = {-0.3f, -0.3f};
  s.domain_max = {0.3f, 0.3f};
  test::add_box(s, -0.2f, -0.2f, 0.2f, 0.2f);
  WallMotion rock;
  rock.rotation_amplitude = 0.2f;
  rock.period = 0.5f;
  s.walls.back().motion = rock;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> jitter(-0.001f, 0.001f), speed(-0.3f, 0.3f);
  const float d = 2.0f * s.small_radius;
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 24; ++i)
      s.small.push_back({-0.19f + d * (float(i) + 0.5f) + jitter(rng), -0.19f + d * (float(j) + 0.5f) + jitter(rng),
                         speed(rng), speed(rng)});
  return s;
}

TEST(FluidDevice, EveryModeGivesTheReferenceBitsOnARandomFluidInARockingTank) {
  expect_every_mode_matches(random_fluid_in_a_rocking_tank(FluidSolver::pbf, 0.05f, 11), 80);
}

// The sph solver in every mode (its kernels: sph_density, sph_force).
TEST(FluidDevice, EveryModeGivesTheReferenceBitsWithTheSphSolver) {
  expect_every_mode_matches(load_scene(scene_path("dam_break_sph.json")), 60);
  expect_every_mode_matches(load_scene(scene_path("hydrostatic_sph.json")), 40);
}

// The sph solver with a random fluid in a rocking tank: the walls' velocity
// enters its viscosity, their motion its wall pressure.
TEST(FluidDevice, EveryModeGivesTheReferenceBitsWithTheSphSolverInARockingTank) {
  expect_every_mode_matches(random_fluid_in_a_rocking_tank(FluidSolver::sph, 0.2f, 13), 80);
}

// sph particles thrown out of a rocking tank leave the domain, where each
// keeps its own density term (FluidSph.ParticlesLeavingTheDomainFlyOn), in
// every mode: tests/oclgrind/fluid_sph.json, the oclgrind check's scene.
TEST(FluidDevice, EveryModeGivesTheReferenceBitsWithSphParticlesLeavingTheDomain) {
  const Scene scene = load_scene(std::string(HETSIM_SOURCE_DIR) + "/tests/oclgrind/fluid_sph.json");
  Simulation reference(scene, {Mode::reference, ""});
  test::run(reference, 35);  // out of the grid's spare cell too, where they are counted
  ASSERT_EQ(reference.outside().small_count, 3);
  expect_every_mode_matches(scene, 35);
}

// The sph solver's passes fill the density and force phases in every mode,
// from the host's timers or the device's events.
TEST(FluidDevice, TheSphSolverFillsItsPhasesInEveryMode) {
  const Scene scene = load_scene(scene_path("dam_break_sph.json"));
  for (Mode mode : {Mode::reference, Mode::cpu, Mode::gpu, Mode::hetero}) {
    Simulation sim(scene, {mode, ""});
    test::run(sim, 3);
    const StepProfile& p = sim.last_profile();
    for (Phase phase : {Phase::grid_build, Phase::fluid_density, Phase::fluid_force})
      EXPECT_GT(p[phase], 0.0) << mode_name(mode) << ": " << name_of(phase);
    for (Phase phase : {Phase::fluid_correction, Phase::fluid_viscosity, Phase::small_collision})
      EXPECT_EQ(p[phase], 0.0) << mode_name(mode) << ": " << name_of(phase);
    EXPECT_NE(sim.description().find("force-based SPH"), std::string::npos) << sim.description();
  }
}

// The fluid coupled with large particles (docs/physics.md, "Coupling with
// large particles"): a tank with 300 disks of wood among the liquid, some
// sinking, some rising, with viscosity (the disks' drag) in every mode.
TEST(FluidDevice, EveryModeGivesTheReferenceBitsWithLargeParticlesInAFluid) {
  const Scene scene = load_scene(scene_path("fluid_large.json"));
  ASSERT_EQ(scene.large.size(), 300u);
  expect_every_mode_matches(scene, 40);
}

// Disks thrown through a jittered liquid without viscosity, walls rocking,
// one disk starting half outside the domain's grid.
TEST(FluidDevice, EveryModeGivesTheReferenceBitsWithThrownDisksInARockingTank) {
  Scene s = test::empty_scene();
  s.small_radius = 0.004f;
  s.fluid = FluidMaterial{};
  s.fluid->rest_density = 1000.0f;
  s.fluid->viscosity = 0.0f;
  s.gravity = {0.0f, -9.81f};
  s.domain_min = {-0.25f, -0.25f};
  s.domain_max = {0.25f, 0.25f};
  test::add_box(s, -0.2f, -0.2f, 0.2f, 0.2f);
  WallMotion rock;
  rock.rotation_amplitude = 0.15f;
  rock.period = 0.5f;
  s.walls.back().motion = rock;
  s.large_density = 800.0f;
  s.large = {{-0.1f, -0.05f, 1.0f, 0.3f, 0.03f},
             {0.08f, -0.12f, -0.6f, 0.8f, 0.02f},
             {0.0f, 0.1f, 0.0f, -1.5f, 0.025f},
             {0.249f, 0.0f, 0.0f, 0.0f, 0.01f}};
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> jitter(-0.0008f, 0.0008f), speed(-0.2f, 0.2f);
  const float d = 2.0f * s.small_radius;
  for (int j = 0; j < 24; ++j)
    for (int i = 0; i < 48; ++i) {
      const float x = -0.19f + d * (float(i) + 0.5f) + jitter(rng), y = -0.19f + d * (float(j) + 0.5f) + jitter(rng);
      bool inside = false;
      for (const LargeParticle& l : s.large) inside |= std::hypot(x - l.x, y - l.y) < l.radius + s.small_radius;
      if (!inside) s.small.push_back({x, y, speed(rng), speed(rng)});
    }
  expect_every_mode_matches(s, 80);
}

// Z-order sorting in the hetero mode (the pool sorts the device's
// positions between steps, the device permutes its state): the unsorted
// reference's bits, by id, with 300 large particles in the liquid.
// The hetero mode sorted (incrementally, fully; shared, copy) against the
// unsorted reference, by id, over `steps`.
void expect_hetero_sorting_matches(const Scene& scene, int steps) {
  Simulation reference(scene, {Mode::reference, ""});
  const std::vector<ParticleRecord> expected = test::run(reference, steps);
  for (SortMode sort : {SortMode::incremental, SortMode::full}) {
    for (bool shared : {true, false}) {
      Simulation sim(scene, {Mode::hetero, "", 2, shared, sort});
      EXPECT_EQ(test::first_difference(test::run(sim, steps), expected), "")
          << sim.description() << ": sort " << sort_mode_name(sort) << ", " << (shared ? "shared" : "copy");
    }
  }
}

TEST(FluidDevice, HeteroZOrderSortingGivesTheUnsortedBitsById) {
  expect_hetero_sorting_matches(load_scene(scene_path("fluid_large.json")), 30);
}

// A device of global_memory `bytes` refuses the scene, naming its file.
void expect_refused_with(const Scene& scene, const PhysicsParams& physics, unsigned long long bytes,
                         const std::string& file) {
  DeviceInfo device = select_device("");
  device.global_memory = bytes;
  try {
    check_fluid_device_memory(scene, physics, device);
    FAIL() << "a device of " << bytes << " bytes was accepted for " << file;
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("of device memory for the fluid"), std::string::npos) << e.what();
  }
}

// The device memory check counts the coupling's buffers: a device a byte
// short of the coupled pipeline refuses the scene, naming it, while the
// same fluid without large particles fits.
TEST(FluidDevice, TheMemoryCheckCountsTheCouplingsBuffers) {
  Scene scene = load_scene(scene_path("fluid_large.json"));
  const PhysicsParams physics = derive_physics(scene);
  const FluidSetup setup = make_fluid_setup(scene, physics);
  const unsigned long long coupled = fluid_pipeline_bytes(setup, scene.small.size(), scene.large.size(), 16);
  const unsigned long long alone = fluid_pipeline_bytes(setup, scene.small.size(), 0, 16);
  EXPECT_GT(coupled, alone + scene.small.size() * (sizeof(hs_float2) + 8) + scene.large.size() * 20);
  expect_refused_with(scene, physics, coupled - 1, "fluid_large.json");
  DeviceInfo device = select_device("");
  device.global_memory = coupled - 1;
  scene.large.clear();
  EXPECT_NO_THROW(check_fluid_device_memory(scene, physics, device));
}

// The device memory check counts the sph solver's buffers (the near
// density, its constants, the near density's wall table): a device a byte
// short of the sph pipeline refuses an sph scene, naming it.
TEST(FluidDevice, TheMemoryCheckCountsTheSphBuffers) {
  const Scene scene = load_scene(scene_path("dam_break_sph.json"));
  const PhysicsParams physics = derive_physics(scene);
  const unsigned long long sph = fluid_pipeline_bytes(make_sph_setup(scene, physics), scene.small.size(), 0, 16);
  const unsigned long long pbf = fluid_pipeline_bytes(make_fluid_setup(scene, physics), scene.small.size(), 0, 16);
  EXPECT_GE(sph, pbf + scene.small.size() * sizeof(float) + sizeof(hs_sph_params));
  expect_refused_with(scene, physics, sph - 1, "dam_break_sph.json");
  DeviceInfo device = select_device("");
  device.global_memory = sph;
  EXPECT_NO_THROW(check_fluid_device_memory(scene, physics, device));
}

// Z-order sorting of the sph fluid in the hetero mode (the pool sorts the
// device's positions between steps, the device permutes its state): the
// unsorted reference's bits, by id.
TEST(FluidDevice, HeteroZOrderSortingWithTheSphSolverGivesTheUnsortedBitsById) {
  const Scene scene = load_scene(scene_path("dam_break_sph.json"));
  ASSERT_EQ(scene.fluid->solver, FluidSolver::sph);
  expect_hetero_sorting_matches(scene, 30);
}

using test::input_buffer;
using test::read_back;
using test::same_bits;
using test::set_args;

// Each coupled kernel against the host's call of the same function
// (cl/fluid.h), on the tank of fluid_large.json after 30 host steps around
// fixed disks moving with random velocities, some fluid particles set just
// inside a disk so that the pushes have work: the same bits.
TEST(FluidDevice, CoupledKernelsMatchTheHostBitForBit) {
  const DeviceInfo device = select_device("");
  const Scene scene = load_scene(scene_path("fluid_large.json"));
  const PhysicsParams physics = derive_physics(scene);
  const std::vector<hs_wall> walls = walls_at(scene, 0.0);
  SmallState state = initial_small_state(scene), next;
  LargeState large = initial_large_state(scene);
  {
    PbfSolver solver(scene, physics);
    CellGrid scratch;
    StepProfile profile;
    std::vector<hs_float2> force;
    for (int s = 0; s < 30; ++s) {
      ASSERT_EQ(solver.step(state, large, walls, serial_fluid_dispatch(), next, scratch, profile, force),
                HS_NO_FAILURE);
      std::swap(state, next);
    }
  }
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> speed(-0.5f, 0.5f);
  for (hs_float2& v : large.velocity) v = {speed(rng), speed(rng)};
  for (std::size_t l = 0; l < 40; ++l)
    state.position[l * 50] = large.position[l] + hs_float2{large.radius[l] - 0.5f * scene.small_radius, 0.0f};

  test::CoupledPassInputs in(scene, physics, state, large, walls);
  const FluidSetup& setup = in.setup;
  const hs_fluid_params& p = in.p;
  const CellGrid& cells = in.cells;
  const hs_fluid_disks& disks = in.disks;
  const std::vector<hs_float2>& start = in.start;
  const std::size_t n = state.position.size(), lc = large.position.size();
  in.start[7].x += 3.0f * scene.small_radius;  // a step too long: the finish reports it

  std::vector<float> lambda(n), density(n), cap(n);
  std::vector<hs_float2> corrected(n), moved(n), velocity(n), reaction(2 * lc);
  std::vector<int> pushed(n);
  for (std::size_t i = 0; i < n; ++i)
    lambda[i] = hs_fluid_lambda_coupled(int(i), state.position.data(), cells.cell_of.data(), cells.cell_start.data(),
                                        cells.cell_count.data(), cells.cell_particles.data(), walls.data(),
                                        setup.wall_table.data(), disks, p, &density[i]);
  for (std::size_t i = 0; i < n; ++i) {
    hs_fluid_coupled_record record;
    corrected[i] = hs_fluid_correct_coupled(int(i), state.position.data(), start[i], lambda.data(),
                                            cells.cell_of.data(), cells.cell_start.data(), cells.cell_count.data(),
                                            cells.cell_particles.data(), walls.data(), setup.wall_table.data(), disks,
                                            p, &record);
    cap[i] = record.cap;
    moved[i] = record.moved;
    pushed[i] = record.disk_pushed;
    velocity[i] = hs_fluid_xsph(int(i), state.position.data(), state.velocity.data(), cells.cell_of.data(),
                                cells.cell_start.data(), cells.cell_count.data(), cells.cell_particles.data(),
                                walls.data(), setup.wall_table.data(), p) +
                  hs_fluid_disks_drag(state.position[i], state.velocity[i], cells.cell_of[i], disks, p);
  }
  for (std::size_t l = 0; l < lc; ++l) {
    reaction[l] = hs_fluid_large_reaction(int(l), state.position.data(), lambda.data(), cap.data(), moved.data(),
                                          pushed.data(), cells.cell_of.data(), cells.cell_start.data(),
                                          cells.cell_count.data(), cells.cell_particles.data(), disks, p);
    reaction[lc + l] = hs_fluid_large_drag(int(l), state.position.data(), state.velocity.data(),
                                           cells.cell_start.data(), cells.cell_count.data(),
                                           cells.cell_particles.data(), disks, p);
  }
  EXPECT_GE(std::count(pushed.begin(), pushed.end(), 1), 40) << "the disks push";
  EXPECT_GT(std::count_if(lambda.begin(), lambda.end(), [](float l) { return l < 0.0f; }), 100);
  EXPECT_GT(std::count_if(reaction.begin(), reaction.begin() + std::ptrdiff_t(lc),
                          [](hs_float2 r) { return r.x != 0.0f || r.y != 0.0f; }),
            50)
      << "the fluid pushes the disks";
  EXPECT_GT(std::count_if(reaction.begin() + std::ptrdiff_t(lc), reaction.end(),
                          [](hs_float2 r) { return r.x != 0.0f || r.y != 0.0f; }),
            100)
      << "the disks drag the fluid";

  cl::Context context(device.device);
  cl::CommandQueue queue(context, device.device);
  cl::Program program = build_program(context, device, "fluid_pipeline.cl");
  const test::CoupledPassBuffers b(context, scene, in, state, large, walls);
  const cl::Buffer lambda_in = input_buffer(context, lambda), cap_in = input_buffer(context, cap),
                   moved_in = input_buffer(context, moved), pushed_in = input_buffer(context, pushed);
  const std::size_t vec = n * sizeof(hs_float2), word = n * sizeof(float);
  cl::Buffer lambda_out(context, CL_MEM_READ_WRITE, word), density_out(context, CL_MEM_READ_WRITE, word),
      corrected_out(context, CL_MEM_READ_WRITE, vec), cap_out(context, CL_MEM_READ_WRITE, word),
      moved_out(context, CL_MEM_READ_WRITE, vec), pushed_out(context, CL_MEM_READ_WRITE, word),
      reaction_out(context, CL_MEM_READ_WRITE, 2 * lc * sizeof(hs_float2)),
      position_out(context, CL_MEM_READ_WRITE, vec), velocity_out(context, CL_MEM_READ_WRITE, vec);
  const cl::NDRange global((n + 63) / 64 * 64), per_large((lc + 63) / 64 * 64), local(64);
  auto run = [&](cl::Kernel& kernel, const cl::NDRange& range) {
    queue.enqueueNDRangeKernel(kernel, cl::NullRange, range, local);
  };
  // Each kernel reads the host's inputs: each is checked on its own.
  cl::Kernel lambda_kernel(program, "fluid_lambda_coupled");
  set_args(lambda_kernel, b.position, b.cell_of, b.cell_start, b.cell_count, b.cell_particles, b.walls, b.table,
           b.centre, b.radius, b.large_velocity, b.large_start, b.large_count, b.large_index, b.disk_table, b.params,
           lambda_out, density_out);
  run(lambda_kernel, global);
  cl::Kernel correct(program, "fluid_correct_coupled");
  set_args(correct, b.position, b.start, lambda_in, b.cell_of, b.cell_start, b.cell_count, b.cell_particles, b.walls,
           b.table, b.centre, b.radius, b.large_velocity, b.large_start, b.large_count, b.large_index, b.disk_table,
           b.params, corrected_out, cap_out, moved_out, pushed_out);
  run(correct, global);
  cl::Kernel gather(program, "fluid_large_reaction");
  set_args(gather, b.position, lambda_in, cap_in, moved_in, pushed_in, b.cell_of, b.cell_start, b.cell_count,
           b.cell_particles, b.centre, b.radius, b.large_velocity, b.large_start, b.large_count, b.large_index,
           b.disk_table, b.params, cl_int(0), reaction_out);
  run(gather, per_large);
  cl::Kernel drag(program, "fluid_large_drag");
  set_args(drag, b.position, b.velocity, b.cell_start, b.cell_count, b.cell_particles, b.centre, b.radius,
           b.large_velocity, b.large_start, b.large_count, b.large_index, b.disk_table, b.params, cl_int(lc),
           reaction_out);
  run(drag, per_large);
  cl::Kernel finish(program, "fluid_finish_coupled");
  set_args(finish, b.position, b.velocity, b.start, b.ids, b.cell_of, b.cell_start, b.cell_count, b.cell_particles,
           b.walls, b.table, b.centre, b.radius, b.large_velocity, b.large_start, b.large_count, b.large_index,
           b.disk_table, b.params, b.small_params, position_out, velocity_out, b.status, b.outside);
  run(finish, global);
  EXPECT_TRUE(same_bits(read_back<float>(queue, lambda_out, n), lambda));
  EXPECT_TRUE(same_bits(read_back<float>(queue, density_out, n), density));
  EXPECT_TRUE(same_bits(read_back<hs_float2>(queue, corrected_out, n), corrected));
  EXPECT_TRUE(same_bits(read_back<float>(queue, cap_out, n), cap));
  EXPECT_TRUE(same_bits(read_back<hs_float2>(queue, moved_out, n), moved));
  EXPECT_TRUE(same_bits(read_back<int>(queue, pushed_out, n), pushed));
  EXPECT_TRUE(same_bits(read_back<hs_float2>(queue, reaction_out, 2 * lc), reaction));
  EXPECT_TRUE(same_bits(read_back<hs_float2>(queue, position_out, n), state.position));
  EXPECT_TRUE(same_bits(read_back<hs_float2>(queue, velocity_out, n), velocity));
  unsigned int failure = HS_NO_FAILURE;
  for (std::size_t i = 0; i < n; ++i) {
    const hs_float2 step = state.position[i] - start[i];
    if (step.x * step.x + step.y * step.y > p.wall_gap * p.wall_gap)
      failure = std::min(failure, hs_failure(unsigned(state.id[i]), HS_STEP_TOO_FAST));
  }
  EXPECT_EQ(failure, hs_failure(unsigned(state.id[7]), HS_STEP_TOO_FAST));
  EXPECT_EQ(read_back<cl_uint>(queue, b.status, 1)[0], failure);
}

// A too-fast particle stops the device run with its id, keeping the state
// before the step, as in the cpu mode.
TEST(FluidDevice, ATooFastParticleStopsTheDeviceRunAndKeepsTheLastGoodState) {
  for (const char* name : {"hydrostatic.json", "hydrostatic_sph.json"}) {  // pbf, then sph
    Scene s = load_scene(scene_path(name));
    const float dt = derive_physics(s).dt;
    // Given dt and k: the defaults would follow the fast particle's speed.
    s.dt = dt;
    if (s.fluid->solver == FluidSolver::sph) s.fluid->pressure_stiffness = float(sph_constants(s).stiffness);
    s.small[5].vx = 3.0f * s.small_radius / dt;
    for (Mode mode : {Mode::reference, Mode::gpu, Mode::hetero}) {
      Simulation sim(s, {mode, ""});
      const float x = sim.small_particle(5).x;
      try {
        sim.step();
        FAIL() << name << ", " << mode_name(mode) << ": no blow-up detected";
      } catch (const BlowUpError& e) {
        EXPECT_EQ(e.id(), 5) << name << ", " << mode_name(mode);
        EXPECT_NE(std::string(e.what()).find("fluid particle may move at most its radius"), std::string::npos)
            << e.what();
      }
      EXPECT_EQ(sim.steps_taken(), 0);
      EXPECT_EQ(sim.small_particle(5).x, x);
    }
  }
}

}  // namespace
}  // namespace hetsim
