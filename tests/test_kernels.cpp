// Each kernel builds, and each matches its host reference on the device.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>
#include <map>
#include <set>
#include <sstream>

#include "cl/fluid.h"
#include "cl/neighbours.h"
#include "host/cl_runtime.h"
#include "host/cl_small_pipeline.h"
#include "host/errors.h"
#include "host/fluid_reference.h"
#include "host/fluid_sph.h"
#include "cl/fluid_sph.h"
#include "host/reference.h"

namespace hetsim {
namespace {

const std::map<std::string, std::set<std::string>> kKernelsByFile = {
    {"small_pipeline.cl",
     {"grid_assign", "scan_chunk_sums", "scan_chunk_write", "grid_scatter", "grid_sort_cells", "grid_rows", "sort_runs", "collide_small", "collide_bodies_small", "permute_small", "permute_small_rotation",
      "integrate_small", "build_small_lists", "collide_small_listed", "mark_outgrown_lists"}},
    {"large_pipeline.cl", {"large_small_count", "large_forces", "reaction_rank", "merge_reactions", "integrate_large"}},
    {"fluid_pipeline.cl",
     {"fluid_lambda", "fluid_correct", "fluid_xsph", "fluid_predict", "fluid_velocity", "fluid_finish",
      "fluid_lambda_coupled", "fluid_correct_coupled", "fluid_large_reaction", "fluid_large_drag",
      "fluid_finish_coupled", "fluid_lambda_bodies", "fluid_correct_bodies", "fluid_finish_bodies", "sph_density",
      "sph_force"}},
};

TEST(Kernels, EveryKernelBuildsAndIsNamed) {
  const DeviceInfo device = select_device("");
  cl::Context context(device.device);
  for (const auto& [file, expected] : kKernelsByFile) {
    cl::Program program = build_program(context, device, file);
    std::set<std::string> names;
    std::stringstream list(program.getInfo<CL_PROGRAM_KERNEL_NAMES>());
    for (std::string name; std::getline(list, name, ';');) names.insert(name);
    EXPECT_EQ(names, expected) << file;
    for (const std::string& name : expected) EXPECT_NO_THROW(cl::Kernel(program, name.c_str())) << name;
  }
}

TEST(Kernels, BuildFailureNamesFileDeviceAndLog) {
  const DeviceInfo device = select_device("");
  cl::Context context(device.device);
  try {
    build_program_source(context, device, "broken.cl",
                         "__kernel void broken(__global float* x) { x[0] = undeclared_thing; }");
    FAIL() << "a broken kernel built";
  } catch (const DeviceError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("cl/broken.cl"), std::string::npos) << message;
    EXPECT_NE(message.find(device.name), std::string::npos) << message;
    EXPECT_NE(message.find("undeclared_thing"), std::string::npos) << message;  // from the build log
  }
}

TEST(Kernels, UnknownDeviceSelectorListsDevices) {
  try {
    select_device("no-such-device-anywhere");
    FAIL();
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-device-anywhere"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("0: "), std::string::npos) << e.what();
  }
  EXPECT_THROW(select_device("999"), DeviceError);
  EXPECT_NO_THROW(select_device("0"));
}

class PrefixSum : public ::testing::TestWithParam<std::size_t> {};

TEST_P(PrefixSum, MatchesStdExclusiveScan) {
  const std::size_t n = GetParam();
  const DeviceInfo device = select_device("");
  cl::Context context(device.device);
  cl::CommandQueue queue(context, device.device);
  cl::Program program = build_program(context, device, "small_pipeline.cl");
  ClPrefixSum scan(context, program, device.device, n);
  std::mt19937 rng{static_cast<unsigned>(n)};
  std::vector<cl_uint> in(n);
  for (cl_uint& v : in) v = rng() % 7;  // includes runs of zeros, like empty cells
  std::vector<cl_uint> expected(n);
  std::exclusive_scan(in.begin(), in.end(), expected.begin(), cl_uint(0));
  cl::Buffer in_buffer(context, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, n * sizeof(cl_uint), in.data());
  cl::Buffer out_buffer(context, CL_MEM_READ_WRITE, n * sizeof(cl_uint));
  LaunchLog log(queue, false);
  scan.run(queue, in_buffer, out_buffer, n, log);
  std::vector<cl_uint> out(n);
  queue.enqueueReadBuffer(out_buffer, CL_TRUE, 0, n * sizeof(cl_uint), out.data());
  EXPECT_EQ(out, expected);
}

// Sizes around the chunk size and its powers, up to four levels.
INSTANTIATE_TEST_SUITE_P(Sizes, PrefixSum,
                         ::testing::Values(1, 2, 31, 32, 33, 1023, 1024, 1025, 32769, 65537, 1234567));

// Grid build on the device against the counting sort of the reference: the
// same cells, starts, counts and per-cell order (by id), crowded cells and
// particles outside the domain included.
TEST(Kernels, GridMatchesReferenceWithCrowdedCellsAndOutsiders) {
  const DeviceInfo device = select_device("");
  hs_grid grid{};
  grid.origin_x = -1.0f;
  grid.origin_y = -0.5f;
  grid.inv_cell_size = 1.0f / 0.02f;
  grid.nx = 100;
  grid.ny = 50;
  std::mt19937 rng(7);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  SmallState state;
  for (int i = 0; i < 20000; ++i) state.position.push_back({uniform(-1.0f, 1.0f), uniform(-0.5f, 0.5f)});
  for (int i = 0; i < 3000; ++i) state.position.push_back({uniform(0.10f, 0.1199f), uniform(0.2f, 0.2199f)});  // one cell
  for (int i = 0; i < 500; ++i) state.position.push_back({uniform(-0.3f, -0.2999f), 0.0f});  // another
  state.position.push_back({-1.5f, 0.0f});   // left of the grid
  state.position.push_back({0.0f, 0.75f});   // above
  state.position.push_back({1.5f, -2.0f});   // both
  state.position.push_back({std::nanf(""), 0.0f});
  std::shuffle(state.position.begin(), state.position.end(), rng);
  state.velocity.assign(state.position.size(), hs_float2{0.0f, 0.0f});
  // Ids in a shuffled order, as after Z-order sorting: cells are sorted by id.
  state.id.resize(state.position.size());
  std::iota(state.id.begin(), state.id.end(), 0);
  std::shuffle(state.id.begin(), state.id.end(), rng);
  state.angle.assign(state.position.size(), 0.0f);
  state.angular_velocity.assign(state.position.size(), 0.0f);
  state.contacts = empty_contact_table(state.position.size(), HS_SMALL_CONTACTS);

  CellGrid expected, actual;
  build_grid_reference(grid, state.position, state.id, expected);
  ClSmallPipeline pipeline(device, grid, state.position.size(), 0);
  pipeline.upload(state);
  pipeline.build_grid();
  pipeline.read_grid(actual);

  EXPECT_EQ(expected.outside_count, 4);
  EXPECT_EQ(actual.outside_count, expected.outside_count);
  EXPECT_EQ(actual.first_outside, expected.first_outside);
  EXPECT_EQ(actual.cell_of, expected.cell_of);
  EXPECT_EQ(actual.cell_count, expected.cell_count);
  EXPECT_EQ(actual.cell_start, expected.cell_start);
  EXPECT_EQ(actual.cell_particles, expected.cell_particles);
  EXPECT_GE(*std::max_element(expected.cell_count.begin(), expected.cell_count.end()), 3000u);
}

template <class T>
cl::Buffer input_buffer(const cl::Context& context, const std::vector<T>& data) {
  // OpenCL refuses empty buffers: one element at least.
  std::vector<T> padded = data;
  if (padded.empty()) padded.resize(1);
  return cl::Buffer(context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, padded.size() * sizeof(T), padded.data());
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

// The neighbour lists' kernels against the host: lists built from one
// state and used at a later one (every particle moved, by up to 0.3 r, less
// than the 0.45 of the skin that forces a rebuild), in a crowd where some
// particles have more neighbours than a list holds and some are outside the
// grid. The listed gather gives the grid path's bits, on the host and on
// the device, and the lists themselves are the host's.
TEST(Kernels, NeighbourListsMatchTheHostAndTheGridPath) {
  const DeviceInfo device = select_device("");
  const float r = 0.01f;
  hs_small_params p{};
  p.grid.origin_x = -1.0f;
  p.grid.origin_y = -0.5f;
  p.grid.inv_cell_size = 1.0f / (2.0f * r);
  p.grid.nx = 100;
  p.grid.ny = 50;
  p.radius = r;
  p.stiffness = 2e4f;
  p.damping_pair = 0.5f;
  p.damping_wall = 0.7f;
  p.dt = 1e-4f;
  p.inv_dt = 1e4f;
  p.law = {2e4f, 2e4f * 2.0f / 7.0f, 0.5f, 0.4f, 0.2f, 2.25f * 0.04f * 2e4f, 1e-4f, 1e4f, 1};
  p.list_reach = 2.0f * r + 0.8f * r;
  p.list_drift2 = (0.36f * r) * (0.36f * r);
  std::mt19937 rng(11);
  auto uniform = [&](float lo, float hi) { return lo + (hi - lo) * float(rng() >> 8) * (1.0f / 16777216.0f); };
  SmallState built;  // where the lists are built
  for (int i = 0; i < 2000; ++i) built.position.push_back({uniform(-0.9f, 0.9f), uniform(-0.2f, 0.2f)});
  for (int i = 0; i < 40; ++i) built.position.push_back({uniform(0.3f, 0.33f), uniform(0.3f, 0.33f)});  // a crowd
  built.position.push_back({-1.5f, 0.0f});  // outside the grid
  built.position.push_back({0.0f, 0.75f});
  std::shuffle(built.position.begin(), built.position.end(), rng);
  built.position[0] = hs_float2{-1.5f, 0.1f};  // outside the grid at the build
  const std::size_t n = built.position.size();
  built.id.resize(n);
  std::iota(built.id.begin(), built.id.end(), 0);
  std::shuffle(built.id.begin(), built.id.end(), rng);  // as after Z-order sorting
  SmallState now = built;
  for (hs_float2& x : now.position) {
    const float angle = uniform(0.0f, 6.2831853f), step = uniform(0.0f, 0.3f * r);
    x = x + hs_float2{step * std::cos(angle), step * std::sin(angle)};
  }
  now.position[0] = hs_float2{-0.995f, 0.1f};  // now inside: the lists never saw it (the steppers rebuild)
  for (std::size_t i = 0; i < n; ++i) {
    now.velocity.push_back({uniform(-0.5f, 0.5f), uniform(-0.5f, 0.5f)});
    now.angular_velocity.push_back(uniform(-40.0f, 40.0f));
  }
  const std::vector<hs_wall> walls = {{-0.9f, -0.2f, 0.9f, -0.2f, 1.0f / (1.8f * 1.8f), 0, 0, 0, 0, 0, 0},
                                      {0.9f, -0.2f, 0.9f, 0.2f, 1.0f / (0.4f * 0.4f), 0, 0, 0.5f, 0, 0, 0}};
  p.count = int(n);
  p.wall_count = int(walls.size());
  CellGrid built_cells, cells;
  build_grid_reference(p.grid, built.position, built.id, built_cells);
  build_grid_reference(p.grid, now.position, now.id, cells);
  // Some history to find: one grid-path pass from an empty table.
  const std::vector<hs_contact> empty = empty_contact_table(n, HS_SMALL_CONTACTS);
  std::vector<hs_contact> history = empty;
  for (std::size_t i = 0; i < n; ++i)
    hs_small_force(int(i), now.position.data(), now.velocity.data(), now.angular_velocity.data(), now.id.data(),
                   cells.cell_of.data(), cells.cell_start.data(), cells.cell_count.data(), cells.cell_particles.data(),
                   walls.data(), p, empty.data(), history.data());

  std::vector<unsigned int> list(n * HS_LIST_WIDTH, 0u), count(n);
  std::vector<hs_float2> origin(n);
  for (std::size_t i = 0; i < n; ++i)
    hs_build_small_list(int(i), built.position.data(), built_cells.cell_of.data(), built_cells.cell_start.data(),
                        built_cells.cell_count.data(), built_cells.cell_particles.data(), p, list.data(), count.data(),
                        origin.data());
  const auto unusable = std::count(count.begin(), count.end(), unsigned(HS_LIST_UNUSABLE));
  EXPECT_GE(unusable, 40 + 2) << "the crowd and the particles outside the grid";
  EXPECT_LT(unusable, 100);
  std::size_t touching = 0, listed = 0;
  unsigned int failure = HS_NO_FAILURE;  // a row that overflowed (in the crowd)
  std::vector<hs_float2> force(n), listed_force(n);
  std::vector<float> torque(n), listed_torque(n);
  std::vector<hs_contact> rows = empty, listed_rows = empty;
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_FALSE(hs_list_outgrown(now.position[i], origin[i], p.list_drift2) && i != 0) << i;
    const hs_disk_sum a = hs_small_force(int(i), now.position.data(), now.velocity.data(),
                                         now.angular_velocity.data(), now.id.data(), cells.cell_of.data(),
                                         cells.cell_start.data(), cells.cell_count.data(),
                                         cells.cell_particles.data(), walls.data(), p, history.data(), rows.data());
    const hs_disk_sum b = hs_small_force_listed(
        int(i), now.position.data(), now.velocity.data(), now.angular_velocity.data(), now.id.data(),
        cells.cell_of.data(), cells.cell_start.data(), cells.cell_count.data(), cells.cell_particles.data(),
        walls.data(), p, list.data(), count.data(), history.data(), listed_rows.data());
    force[i] = a.force;
    torque[i] = a.torque;
    listed_force[i] = b.force;
    listed_torque[i] = b.torque;
    touching += std::size_t(a.rows.count);
    if (a.rows.overflow) failure = std::min(failure, hs_failure(unsigned(now.id[i]), HS_STEP_CONTACTS_FULL));
    if (count[i] <= HS_LIST_WIDTH) listed += count[i];
  }
  EXPECT_GT(touching, n) << "a dense state: most particles touch some";
  EXPECT_GT(listed, touching) << "the lists hold more than the touching pairs";
  EXPECT_TRUE(same_bits(listed_force, force));
  EXPECT_TRUE(same_bits(listed_torque, torque));
  EXPECT_TRUE(same_bits(listed_rows, rows));

  cl::Context context(device.device);
  cl::CommandQueue queue(context, device.device);
  cl::Program program = build_program(context, device, "small_pipeline.cl");
  const cl::NDRange global((n + 63) / 64 * 64), local(64);
  const cl::Buffer params = input_buffer(context, std::vector<hs_small_params>{p});
  cl::Buffer list_out(context, CL_MEM_READ_WRITE, list.size() * sizeof(cl_uint));
  queue.enqueueFillBuffer(list_out, cl_uint(0), 0, list.size() * sizeof(cl_uint));
  cl::Buffer count_out(context, CL_MEM_READ_WRITE, n * sizeof(cl_uint));
  cl::Buffer origin_out(context, CL_MEM_READ_WRITE, n * sizeof(hs_float2));
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer>(program, "build_small_lists")(
      cl::EnqueueArgs(queue, global, local), input_buffer(context, built.position),
      input_buffer(context, built_cells.cell_of), input_buffer(context, built_cells.cell_start),
      input_buffer(context, built_cells.cell_count), input_buffer(context, built_cells.cell_particles), params,
      list_out, count_out, origin_out);
  cl::Buffer force_out(context, CL_MEM_WRITE_ONLY, n * sizeof(hs_float2));
  cl::Buffer torque_out(context, CL_MEM_WRITE_ONLY, n * sizeof(float));
  cl::Buffer rows_out = input_buffer(context, empty);
  std::vector<cl_uint> status{HS_NO_FAILURE};
  cl::Buffer status_out = input_buffer(context, status);
  const cl::Buffer position = input_buffer(context, now.position);
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer>(program, "collide_small_listed")(
      cl::EnqueueArgs(queue, global, local), position, input_buffer(context, now.velocity),
      input_buffer(context, now.angular_velocity), input_buffer(context, now.id), input_buffer(context, cells.cell_of),
      input_buffer(context, cells.cell_start), input_buffer(context, cells.cell_count),
      input_buffer(context, cells.cell_particles), input_buffer(context, walls), params, list_out, count_out,
      input_buffer(context, history), rows_out, force_out, torque_out, status_out);
  std::vector<cl_uint> outgrown{0u};
  cl::Buffer outgrown_out = input_buffer(context, outgrown);
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer>(program, "mark_outgrown_lists")(
      cl::EnqueueArgs(queue, global, local), position, origin_out, params, outgrown_out);
  std::vector<unsigned int> device_list(list.size()), device_count(n);
  std::vector<hs_float2> device_origin(n), device_force(n);
  std::vector<float> device_torque(n);
  std::vector<hs_contact> device_rows(rows.size());
  queue.enqueueReadBuffer(list_out, CL_TRUE, 0, list.size() * sizeof(cl_uint), device_list.data());
  queue.enqueueReadBuffer(count_out, CL_TRUE, 0, n * sizeof(cl_uint), device_count.data());
  queue.enqueueReadBuffer(origin_out, CL_TRUE, 0, n * sizeof(hs_float2), device_origin.data());
  queue.enqueueReadBuffer(force_out, CL_TRUE, 0, n * sizeof(hs_float2), device_force.data());
  queue.enqueueReadBuffer(torque_out, CL_TRUE, 0, n * sizeof(float), device_torque.data());
  queue.enqueueReadBuffer(rows_out, CL_TRUE, 0, rows.size() * sizeof(hs_contact), device_rows.data());
  queue.enqueueReadBuffer(status_out, CL_TRUE, 0, sizeof(cl_uint), status.data());
  queue.enqueueReadBuffer(outgrown_out, CL_TRUE, 0, sizeof(cl_uint), outgrown.data());
  EXPECT_EQ(device_count, count);
  EXPECT_EQ(device_list, list);
  EXPECT_TRUE(same_bits(device_origin, origin));
  EXPECT_TRUE(same_bits(device_force, force));
  EXPECT_TRUE(same_bits(device_torque, torque));
  EXPECT_TRUE(same_bits(device_rows, rows));
  EXPECT_EQ(status[0], failure);
  EXPECT_NE(outgrown[0], 0u) << "particle 0 came from outside the grid: far from where its list was built";
}

// `steps` serial steps of a fluid solver (PbfSolver or SphSolver) with the
// walls fixed; false at a failure.
template <class Solver>
bool advance_serially(Solver& solver, const std::vector<hs_wall>& walls, int steps, SmallState& state) {
  SmallState next;
  CellGrid scratch;
  StepProfile profile;
  for (int s = 0; s < steps; ++s) {
    if (solver.step(state, walls, serial_fluid_dispatch(), next, scratch, profile) != HS_NO_FAILURE) return false;
    std::swap(state, next);
  }
  return true;
}

// The fluid's three passes on the device give the host's bits, on a dam
// break in mid-surge (the host has advanced it 150 steps).
TEST(Kernels, FluidPassesMatchTheHostBitForBit) {
  const DeviceInfo device = select_device("");
  const Scene scene = load_scene(std::string(HETSIM_SOURCE_DIR) + "/scenes/dam_break.json");
  const PhysicsParams physics = derive_physics(scene);
  const std::vector<hs_wall> walls = walls_at(scene, 0.0);
  SmallState state = initial_small_state(scene);
  PbfSolver solver(scene, physics);
  ASSERT_TRUE(advance_serially(solver, walls, 150, state));
  const FluidSetup setup = make_fluid_setup(scene, physics);
  const std::size_t n = state.position.size();
  CellGrid cells;
  const hs_fluid_params p = fluid_pass_setup(setup, state, walls, cells);
  // Starts a little off the current positions, so keep_inside has work.
  std::vector<hs_float2> start(n);
  for (std::size_t i = 0; i < n; ++i) start[i] = state.position[i] - state.velocity[i] * p.dt;

  std::vector<float> lambda(n), density(n);
  std::vector<hs_float2> corrected(n), velocity(n);
  for (std::size_t i = 0; i < n; ++i)
    lambda[i] = hs_fluid_lambda(int(i), state.position.data(), cells.cell_of.data(), cells.cell_start.data(),
                                cells.cell_count.data(), cells.cell_particles.data(), walls.data(),
                                setup.wall_table.data(), p, &density[i]);
  for (std::size_t i = 0; i < n; ++i) {
    hs_float2 from_walls;
    const hs_float2 moved = state.position[i] + hs_fluid_correction(int(i), state.position.data(), lambda.data(),
                                                                    cells.cell_of.data(), cells.cell_start.data(),
                                                                    cells.cell_count.data(),
                                                                    cells.cell_particles.data(), walls.data(),
                                                                    setup.wall_table.data(), p, &from_walls);
    corrected[i] = hs_fluid_keep_inside(moved, start[i], walls.data(), p);
    velocity[i] = hs_fluid_xsph(int(i), state.position.data(), state.velocity.data(), cells.cell_of.data(),
                                cells.cell_start.data(), cells.cell_count.data(), cells.cell_particles.data(),
                                walls.data(), setup.wall_table.data(), p);
  }
  EXPECT_GT(std::count_if(lambda.begin(), lambda.end(), [](float l) { return l < 0.0f; }), 100)
      << "the state is compressed somewhere";

  cl::Context context(device.device);
  cl::CommandQueue queue(context, device.device);
  cl::Program program = build_program(context, device, "fluid_pipeline.cl");
  const cl::Buffer position = input_buffer(context, state.position), velocity_in = input_buffer(context, state.velocity),
                   start_in = input_buffer(context, start), cell_of = input_buffer(context, cells.cell_of),
                   cell_start = input_buffer(context, cells.cell_start),
                   cell_count = input_buffer(context, cells.cell_count),
                   cell_particles = input_buffer(context, cells.cell_particles), walls_in = input_buffer(context, walls),
                   table = input_buffer(context, setup.wall_table),
                   params = input_buffer(context, std::vector<hs_fluid_params>{p}),
                   lambda_in = input_buffer(context, lambda);
  cl::Buffer lambda_out(context, CL_MEM_WRITE_ONLY, n * sizeof(float));
  cl::Buffer density_out(context, CL_MEM_WRITE_ONLY, n * sizeof(float));
  cl::Buffer corrected_out(context, CL_MEM_WRITE_ONLY, n * sizeof(hs_float2));
  cl::Buffer velocity_out(context, CL_MEM_WRITE_ONLY, n * sizeof(hs_float2));
  const cl::NDRange global((n + 63) / 64 * 64), local(64);
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer>(program, "fluid_lambda")(
      cl::EnqueueArgs(queue, global, local), position, cell_of, cell_start, cell_count, cell_particles, walls_in, table,
      params, lambda_out, density_out);
  // The correction reads the host's lambda: each pass is checked on its own.
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer, cl::Buffer>(program, "fluid_correct")(
      cl::EnqueueArgs(queue, global, local), position, start_in, lambda_in, cell_of, cell_start, cell_count,
      cell_particles, walls_in, table, params, corrected_out);
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer>(program, "fluid_xsph")(
      cl::EnqueueArgs(queue, global, local), position, velocity_in, cell_of, cell_start, cell_count, cell_particles,
      walls_in, table, params, velocity_out);
  std::vector<float> device_lambda(n), device_density(n);
  std::vector<hs_float2> device_corrected(n), device_velocity(n);
  queue.enqueueReadBuffer(lambda_out, CL_TRUE, 0, n * sizeof(float), device_lambda.data());
  queue.enqueueReadBuffer(density_out, CL_TRUE, 0, n * sizeof(float), device_density.data());
  queue.enqueueReadBuffer(corrected_out, CL_TRUE, 0, n * sizeof(hs_float2), device_corrected.data());
  queue.enqueueReadBuffer(velocity_out, CL_TRUE, 0, n * sizeof(hs_float2), device_velocity.data());
  EXPECT_TRUE(same_bits(device_lambda, lambda));
  EXPECT_TRUE(same_bits(device_density, density));
  EXPECT_TRUE(same_bits(device_corrected, corrected));
  EXPECT_TRUE(same_bits(device_velocity, velocity));
}

// The sph solver's two passes on the device give the host's bits, on its
// dam break in mid-surge (150 host steps) in a tank whose walls move, so
// the walls' velocity and pressure both take part.
TEST(Kernels, SphPassesMatchTheHostBitForBit) {
  const DeviceInfo device = select_device("");
  Scene scene = load_scene(std::string(HETSIM_SOURCE_DIR) + "/scenes/dam_break_sph.json");
  WallMotion motion;
  motion.velocity = {0.05f, 0.02f};
  motion.angular_velocity = 0.3f;
  motion.pivot = {0.25f, 0.15f};
  scene.walls[0].motion = motion;
  const PhysicsParams physics = derive_physics(scene);
  const std::vector<hs_wall> walls = walls_at(scene, 0.01);
  SmallState state = initial_small_state(scene);
  SphSolver solver(scene, physics);
  ASSERT_TRUE(advance_serially(solver, walls, 150, state));
  const FluidSetup setup = make_sph_setup(scene, physics);
  const hs_sph_params sph = *setup.sph;
  const std::size_t n = state.position.size();
  CellGrid cells;
  const hs_fluid_params p = fluid_pass_setup(setup, state, walls, cells);
  std::vector<float> density(n), near(n);
  std::vector<hs_float2> position(n), velocity(n);
  for (std::size_t i = 0; i < n; ++i)
    density[i] = hs_sph_density(int(i), state.position.data(), cells.cell_of.data(), cells.cell_start.data(),
                                cells.cell_count.data(), cells.cell_particles.data(), walls.data(),
                                setup.wall_table.data(), p, sph, &near[i]);
  int pushed_by_walls = 0;
  for (std::size_t i = 0; i < n; ++i) {
    hs_float2 from_walls;
    const hs_float2 a = hs_sph_pressure_acceleration(
        int(i), state.position.data(), density.data(), near.data(), cells.cell_of.data(), cells.cell_start.data(),
        cells.cell_count.data(), cells.cell_particles.data(), walls.data(), setup.wall_table.data(), p, sph,
        &from_walls);
    if (from_walls.x != 0.0f || from_walls.y != 0.0f) ++pushed_by_walls;
    hs_float2 contact;
    velocity[i] = hs_sph_advance(int(i), state.position.data(), state.velocity.data(), a, cells.cell_of.data(),
                                 cells.cell_start.data(), cells.cell_count.data(), cells.cell_particles.data(),
                                 walls.data(), setup.wall_table.data(), p, &position[i], &contact);
  }
  EXPECT_GT(pushed_by_walls, 30) << "the walls push on the liquid";
  EXPECT_GT(std::count_if(density.begin(), density.end(), [&](float r) { return r > sph.rest_density; }), 100)
      << "the state is compressed somewhere";

  hs_small_params small{};
  small.grid = make_small_grid(scene);
  small.count = int(n);
  cl::Context context(device.device);
  cl::CommandQueue queue(context, device.device);
  cl::Program program = build_program(context, device, "fluid_pipeline.cl");
  const cl::Buffer position_in = input_buffer(context, state.position),
                   velocity_in = input_buffer(context, state.velocity), ids = input_buffer(context, state.id),
                   cell_of = input_buffer(context, cells.cell_of), cell_start = input_buffer(context, cells.cell_start),
                   cell_count = input_buffer(context, cells.cell_count),
                   cell_particles = input_buffer(context, cells.cell_particles), walls_in = input_buffer(context, walls),
                   table = input_buffer(context, setup.wall_table),
                   params = input_buffer(context, std::vector<hs_fluid_params>{p}),
                   sph_params = input_buffer(context, std::vector<hs_sph_params>{sph}),
                   small_params = input_buffer(context, std::vector<hs_small_params>{small}),
                   density_in = input_buffer(context, density), near_in = input_buffer(context, near);
  cl::Buffer density_out(context, CL_MEM_WRITE_ONLY, n * sizeof(float));
  cl::Buffer near_out(context, CL_MEM_WRITE_ONLY, n * sizeof(float));
  cl::Buffer position_out(context, CL_MEM_WRITE_ONLY, n * sizeof(hs_float2));
  cl::Buffer velocity_out(context, CL_MEM_WRITE_ONLY, n * sizeof(hs_float2));
  const cl_uint no_failure = HS_NO_FAILURE;
  const cl_int outside_init[2] = {0, 0x7fffffff};
  cl::Buffer status(context, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, sizeof no_failure, const_cast<cl_uint*>(&no_failure));
  cl::Buffer outside(context, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, sizeof outside_init,
                     const_cast<cl_int*>(outside_init));
  const cl::NDRange global((n + 63) / 64 * 64), local(64);
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer, cl::Buffer>(program, "sph_density")(
      cl::EnqueueArgs(queue, global, local), position_in, cell_of, cell_start, cell_count, cell_particles, walls_in,
      table, params, sph_params, density_out, near_out);
  // The force pass reads the host's densities: each pass is checked on its own.
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer>(program, "sph_force")(
      cl::EnqueueArgs(queue, global, local), position_in, velocity_in, density_in, near_in, ids, cell_of, cell_start,
      cell_count, cell_particles, walls_in, table, params, sph_params, small_params, position_out, velocity_out,
      status, outside);
  std::vector<float> device_density(n), device_near(n);
  std::vector<hs_float2> device_position(n), device_velocity(n);
  cl_uint device_status = 0;
  queue.enqueueReadBuffer(density_out, CL_TRUE, 0, n * sizeof(float), device_density.data());
  queue.enqueueReadBuffer(near_out, CL_TRUE, 0, n * sizeof(float), device_near.data());
  queue.enqueueReadBuffer(position_out, CL_TRUE, 0, n * sizeof(hs_float2), device_position.data());
  queue.enqueueReadBuffer(velocity_out, CL_TRUE, 0, n * sizeof(hs_float2), device_velocity.data());
  queue.enqueueReadBuffer(status, CL_TRUE, 0, sizeof device_status, &device_status);
  EXPECT_TRUE(same_bits(device_density, density));
  EXPECT_TRUE(same_bits(device_near, near));
  EXPECT_TRUE(same_bits(device_position, position));
  EXPECT_TRUE(same_bits(device_velocity, velocity));
  EXPECT_EQ(device_status, cl_uint(HS_NO_FAILURE));
}

TEST(Kernels, CellIndexNeverClampsIntoBorderCells) {
  hs_grid grid{};
  grid.origin_x = 0.0f;
  grid.origin_y = 0.0f;
  grid.inv_cell_size = 10.0f;
  grid.nx = 10;
  grid.ny = 10;
  EXPECT_EQ(hs_cell_index(grid, {0.05f, 0.05f}), 0);
  EXPECT_EQ(hs_cell_index(grid, {0.95f, 0.95f}), 99);
  EXPECT_EQ(hs_cell_index(grid, {-0.0001f, 0.5f}), -1);
  EXPECT_EQ(hs_cell_index(grid, {1.0001f, 0.5f}), -1);
  EXPECT_EQ(hs_cell_index(grid, {0.5f, 1e30f}), -1);
  EXPECT_EQ(hs_cell_index(grid, {std::nanf(""), 0.5f}), -1);
  EXPECT_EQ(hs_cell_index(grid, {0.5f, -INFINITY}), -1);
}

}  // namespace
}  // namespace hetsim
