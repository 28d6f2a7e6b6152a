// What the coupled fluid kernels' tests against the host (tests/test_fluid_device.cpp,
// tests/test_fluid_bodies.cpp) feed both sides: the fluid's constants, the
// grids of a state and of the large particles, the disks, the steps' start
// positions; and the same as device buffers.
#pragma once

#include <CL/opencl.hpp>
#include <span>
#include <vector>

#include "host/fluid_reference.h"
#include "host/physics.h"
#include "host/reference.h"
#include "host/state.h"
#include "tests/test_cl_support.h"

namespace hetsim::test {

// The host side; `disks` points into `large` (the caller's) and large_grid,
// so it is neither copied nor moved.
struct CoupledPassInputs {
  FluidSetup setup;
  hs_fluid_params p;
  CellGrid cells;
  LargeGrid large_grid;
  hs_fluid_disks disks{};
  std::vector<hs_float2> start;  // the position a step before: x - v dt

  CoupledPassInputs(const Scene& scene, const PhysicsParams& physics, const SmallState& state,
                    const LargeState& large, std::span<const hs_wall> walls)
      : setup(make_fluid_setup(scene, physics)), p(setup.params) {
    p.count = int(state.position.size());
    p.wall_count = int(walls.size());
    p.large_count = int(large.position.size());
    build_grid_reference(p.grid, state.position, state.id, cells);
    build_large_grid(p.large_grid, large.position, large_grid);
    disks = {large.position.data(),         large.radius.data(),          large.velocity.data(),
             large_grid.cell_start.data(), large_grid.cell_count.data(), large_grid.cell_index.data(),
             setup.disk_table.data()};
    start.resize(state.position.size());
    for (std::size_t i = 0; i < start.size(); ++i) start[i] = state.position[i] - state.velocity[i] * p.dt;
  }
  CoupledPassInputs(const CoupledPassInputs&) = delete;
  CoupledPassInputs& operator=(const CoupledPassInputs&) = delete;
};

// The same inputs on the device, the small particles' grid parameters of
// the finish's outside count, and the finish's status and outside report
// (no failure; no particle outside).
struct CoupledPassBuffers {
  cl::Buffer position, velocity, start, ids, cell_of, cell_start, cell_count, cell_particles, walls, table, params;
  cl::Buffer centre, radius, large_velocity, large_start, large_count, large_index, disk_table, small_params;
  cl::Buffer status, outside;

  CoupledPassBuffers(const cl::Context& context, const Scene& scene, const CoupledPassInputs& in,
                     const SmallState& state, const LargeState& large, const std::vector<hs_wall>& walls_now)
      : position(input_buffer(context, state.position)),
        velocity(input_buffer(context, state.velocity)),
        start(input_buffer(context, in.start)),
        ids(input_buffer(context, state.id)),
        cell_of(input_buffer(context, in.cells.cell_of)),
        cell_start(input_buffer(context, in.cells.cell_start)),
        cell_count(input_buffer(context, in.cells.cell_count)),
        cell_particles(input_buffer(context, in.cells.cell_particles)),
        walls(input_buffer(context, walls_now)),
        table(input_buffer(context, in.setup.wall_table)),
        params(input_buffer(context, std::vector<hs_fluid_params>{in.p})),
        centre(input_buffer(context, large.position)),
        radius(input_buffer(context, large.radius)),
        large_velocity(input_buffer(context, large.velocity)),
        large_start(input_buffer(context, in.large_grid.cell_start)),
        large_count(input_buffer(context, in.large_grid.cell_count)),
        large_index(input_buffer(context, in.large_grid.cell_index)),
        disk_table(input_buffer(context, in.setup.disk_table)) {
    hs_small_params small{};
    small.grid = make_small_grid(scene);
    small.count = int(state.position.size());
    small_params = input_buffer(context, std::vector<hs_small_params>{small});
    cl_uint status_init = HS_NO_FAILURE;
    cl_int outside_init[2] = {0, 0x7fffffff};
    status = cl::Buffer(context, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, sizeof status_init, &status_init);
    outside = cl::Buffer(context, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, sizeof outside_init, outside_init);
  }
};

}  // namespace hetsim::test
