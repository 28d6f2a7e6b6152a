// Each kernel builds, and each matches its host reference on the device.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <map>
#include <set>
#include <sstream>

#include "host/cl_runtime.h"
#include "host/cl_small_pipeline.h"
#include "host/errors.h"
#include "host/reference.h"

namespace hetsim {
namespace {

const std::map<std::string, std::set<std::string>> kKernelsByFile = {
    {"small_pipeline.cl",
     {"grid_assign", "scan_chunk_sums", "scan_chunk_write", "grid_scatter", "grid_sort_cells", "grid_rows", "sort_runs", "collide_small", "collide_bodies_small", "permute_small",
      "integrate_small"}},
    {"large_pipeline.cl", {"large_small_count", "large_forces", "reaction_rank", "merge_reactions", "integrate_large"}},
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
