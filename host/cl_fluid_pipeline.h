// The fluid's step on an OpenCL device (docs/physics.md, "The fluid"): the
// same passes as PbfSolver::step (host/fluid_reference.h), in its order and
// with its expressions, as the kernels of fluid_pipeline.cl, over the grid
// build of small_pipeline.cl (grid_assign, the device prefix sum,
// grid_scatter, grid_sort_cells) on the fluid's grid of cells h wide. Every
// command goes through the LaunchLog, named, so the step's phases fill from
// the device's events (scheduler/step_common.cpp). A setup with sph
// constants (make_sph_setup) runs SphSolver::step (host/fluid_sph.h)
// instead: the grid of the current positions, sph_density, sph_force.
#pragma once

#include <CL/opencl.hpp>
#include <span>
#include <vector>

#include "cl/types.h"
#include "host/cl_prefix_sum.h"
#include "host/cl_runtime.h"
#include "host/fluid_reference.h"
#include "host/modes.h"
#include "host/state.h"

namespace hetsim {

class ClFluidPipeline {
 public:
  // `setup`: the fluid's parameters and wall table (make_fluid_setup);
  // `small_grid`: the small particles' grid, on which the particles outside
  // the domain are counted. shared memory: the state buffers are host
  // visible (CL_MEM_ALLOC_HOST_PTR), otherwise device only.
  ClFluidPipeline(const DeviceInfo& device, FluidSetup setup, const hs_grid& small_grid, std::size_t particle_count,
                  std::size_t wall_count, bool profiling = false, MemoryMode memory = MemoryMode::copy);

  void upload(const SmallState& state);
  // Positions and velocities of the current state.
  void download(SmallState& state);
  // Positions and velocities of the integrated state, before commit().
  void download_next(SmallState& state);

  // Enqueues one step (walls of this step) and flushes; finish() waits.
  void enqueue_step(std::span<const hs_wall> walls);
  // Waits for the step; returns its failure (HS_NO_FAILURE when all is well)
  // and the particles outside the domain after it (count, lowest id or -1).
  unsigned int finish(int& outside_count, int& first_outside);
  // Makes the integrated state current (after a successful finish).
  void commit() { current_ = 1 - current_; }

  LaunchLog& launch_log() { return log_; }
  const DeviceInfo& device() const { return device_; }
  MemoryMode memory() const { return memory_; }

 private:
  cl::Buffer make_state_buffer(std::size_t bytes) const;
  // The grid of `positions` into cell_of_ .. cell_particles_.
  void enqueue_grid(const cl::Buffer& positions, const cl::NDRange& global, const cl::NDRange& local);
  void enqueue_pbf(const cl::Buffer& position, const cl::Buffer& velocity, int next, const cl::NDRange& global,
                   const cl::NDRange& local);
  void run(const char* name, cl::Kernel& kernel, const cl::NDRange& global, const cl::NDRange& local);
  cl::NDRange per_particle() const { return cl::NDRange(round_up(count_, group_)); }

  DeviceInfo device_;
  MemoryMode memory_;
  FluidSetup setup_;
  cl::Context context_;
  cl::CommandQueue queue_;
  cl::Program grid_program_, fluid_program_;
  LaunchLog log_;
  std::size_t count_, cells_, wall_capacity_;
  std::size_t group_;
  ClPrefixSum scan_;
  int current_ = 0;

  cl::Buffer position_[2], velocity_[2], ids_;
  cl::Buffer predicted_, corrected_, step_velocity_, lambda_, density_;
  cl::Buffer cell_of_, rank_, cell_count_, cell_start_, cell_particles_, grid_outside_;
  cl::Buffer walls_, table_, fluid_params_, grid_params_, small_params_, status_, outside_;
  cl::Buffer near_density_, sph_params_;  // sph only
  // Host memory read by non-blocking writes: it must outlive the enqueue.
  hs_fluid_params params_host_{};
  hs_small_params grid_params_host_{}, small_params_host_{};
  std::vector<hs_wall> walls_host_;
  const cl_int outside_init_[2] = {0, 0x7fffffff};  // count, lowest id
  cl_uint status_host_ = 0;
  cl_int outside_host_[2] = {0, -1};
  // Made once; their arguments are set at every launch.
  cl::Kernel predict_, assign_, scatter_, sort_cells_, lambda_kernel_, correct_, velocity_kernel_, finish_;
  cl::Kernel sph_density_, sph_force_;
};

}  // namespace hetsim
