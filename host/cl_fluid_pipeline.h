// The fluid's step on an OpenCL device (docs/physics.md, "The fluid"): the
// same passes as PbfSolver::step (host/fluid_reference.h), in its order and
// with its expressions, as the kernels of fluid_pipeline.cl, over the grid
// build of small_pipeline.cl (grid_assign, the device prefix sum,
// grid_scatter, grid_sort_cells) on the fluid's grid of cells h wide. Every
// command goes through the LaunchLog, named, so the step's phases fill from
// the device's events (scheduler/step_common.cpp). Coupled with large
// particles (docs/execution.md, "The fluid"), each step takes their state
// at its start and their grid (build_large_grid), runs the coupled passes
// and gathers each large particle's reaction on the device. A setup with
// sph constants (make_sph_setup) runs SphSolver::step (host/fluid_sph.h)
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

// Device bytes of the fluid pipeline (every buffer it makes), and the check
// that they fit the device: a SceneError naming the scene's small particles
// and what to do otherwise.
// `bodies`: the rigid bodies coupled with the fluid.
unsigned long long fluid_pipeline_bytes(const FluidSetup& setup, std::size_t particles, std::size_t large_count,
                                        std::size_t walls, std::size_t bodies = 0);
void check_fluid_device_memory(const Scene& scene, const PhysicsParams& physics, const DeviceInfo& device);

class ClFluidPipeline {
 public:
  // `setup`: the fluid's parameters and wall table (make_solver_setup);
  // `small_grid`: the small particles' grid, on which the particles outside
  // the domain are counted. shared memory: the state buffers are host
  // visible (CL_MEM_ALLOC_HOST_PTR), otherwise device only.
  // `large_count`: the large particles coupled with the fluid (0: none; with
  // no fluid particles there is no coupling either). `body_count`: the
  // rigid bodies coupled with the fluid (0: none), each with its shape; the
  // demo's pointer may add one shape of no body.
  ClFluidPipeline(const DeviceInfo& device, FluidSetup setup, const hs_grid& small_grid, std::size_t particle_count,
                  std::size_t wall_count, bool profiling = false, MemoryMode memory = MemoryMode::copy,
                  std::size_t large_count = 0, std::size_t body_count = 0);

  void upload(const SmallState& state);
  // Positions and velocities of the current state.
  void download(SmallState& state);
  // Positions and velocities of the integrated state, before commit().
  void download_next(SmallState& state);

  // Enqueues one step (walls of this step; the large particles at its
  // start when coupled, else ignored; the bodies' shapes at its start when
  // built with bodies, else ignored) and flushes; finish() waits.
  void enqueue_step(std::span<const hs_wall> walls, const LargeState& large, const BodyContacts& bodies = {});
  void enqueue_step(std::span<const hs_wall> walls) { enqueue_step(walls, LargeState{}); }
  // Waits for the step; returns its failure (HS_NO_FAILURE when all is well)
  // and the particles outside the domain after it (count, lowest id or -1).
  unsigned int finish(int& outside_count, int& first_outside);
  // Coupled with large particles (whose integration needs large_forces()).
  bool coupled() const { return large_count_ > 0; }
  // Coupled with rigid bodies: the _bodies passes run (with the large
  // particles too, if any), and body_sums() holds the fluid's reactions.
  bool with_bodies() const { return body_count_ > 0; }
  // After finish(), with bodies: the fluid's reaction sums on the bodies
  // (HS_BODY_SUM_WORDS words per body, fixed point, see add_fixed_sums).
  const std::vector<unsigned int>& body_sums() const { return body_sums_host_; }
  // After finish(), coupled: the fluid's force on each large particle
  // (fluid_large_forces over the device's reaction sums).
  void large_forces(std::vector<hs_float2>& force) const;
  // Makes the integrated state current (after a successful finish).
  void commit() { current_ = 1 - current_; }

  // Z-order sorting between steps: the current positions for the host to
  // sort (mapped in the shared mode, read back in the copy mode), valid
  // until release_positions(); then the new order (new slot k takes the
  // particle of slot order[k]) applied on the device by the small
  // pipeline's permute_small.
  std::span<const hs_float2> positions_for_host();
  void release_positions();
  void apply_order(const std::vector<std::uint32_t>& order);

  LaunchLog& launch_log() { return log_; }
  const DeviceInfo& device() const { return device_; }
  MemoryMode memory() const { return memory_; }

 private:
  cl::Buffer make_state_buffer(std::size_t bytes) const;
  // Copies `bytes` of `host` into a host-visible buffer: mapped in place in
  // the shared mode, a non-blocking write otherwise (`host` outlives it).
  void put(const char* name, const cl::Buffer& buffer, const void* host, std::size_t bytes);
  void enqueue_coupled_passes(const cl::Buffer& position);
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
  std::size_t count_, cells_, wall_capacity_, large_count_, body_count_, shape_capacity_ = 1;
  // The coupled passes run (large particles or bodies).
  bool any_coupling() const { return large_count_ > 0 || body_count_ > 0; }
  std::size_t group_;
  ClPrefixSum scan_;
  int current_ = 0;

  cl::Buffer position_[2], velocity_[2], ids_, ids_spare_, order_;
  std::vector<hs_float2> host_positions_;
  std::vector<std::uint32_t> order_host_;
  void* mapped_positions_ = nullptr;
  cl::Buffer predicted_, corrected_, step_velocity_, lambda_, density_;
  cl::Buffer cell_of_, rank_, cell_count_, cell_start_, cell_particles_, grid_outside_;
  cl::Buffer walls_, table_, fluid_params_, grid_params_, small_params_, status_, outside_;
  cl::Buffer near_density_, sph_params_;  // sph only
  // The coupling: the large particles and their grid (host visible in the
  // shared mode), the per-particle records of the corrections, and the
  // reaction sums (iterations + 1 per large particle, host visible).
  cl::Buffer large_centre_, large_radius_, large_velocity_, large_start_, large_cell_count_, large_index_;
  cl::Buffer disk_table_, cap_, moved_, disk_pushed_, reaction_;
  LargeState large_host_;
  LargeGrid large_grid_host_;
  std::vector<hs_float2> reaction_host_;
  // The bodies: their shapes and contact constants at the step's start,
  // and the fluid's reaction sums (host visible in the shared mode).
  cl::Buffer shapes_, body_params_, body_sums_;
  std::vector<hs_body_shape> shapes_host_;
  hs_body_params body_params_host_{};
  std::vector<unsigned int> body_sums_host_;
  // Host memory read by non-blocking writes: it must outlive the enqueue.
  hs_fluid_params params_host_{};
  hs_small_params grid_params_host_{}, small_params_host_{};
  std::vector<hs_wall> walls_host_;
  const cl_int outside_init_[2] = {0, 0x7fffffff};  // count, lowest id
  cl_uint status_host_ = 0;
  cl_int outside_host_[2] = {0, -1};
  // Made once; their arguments are set at every launch.
  cl::Kernel predict_, assign_, scatter_, sort_cells_, lambda_kernel_, correct_, velocity_kernel_, finish_, permute_;
  cl::Kernel lambda_coupled_, correct_coupled_, reaction_kernel_, drag_kernel_, finish_coupled_;
  cl::Kernel lambda_bodies_, correct_bodies_, finish_bodies_;
  cl::Kernel sph_density_, sph_force_;
};

}  // namespace hetsim
