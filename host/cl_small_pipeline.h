// The small-particle pipeline on an OpenCL device: grid build (counting sort
// with a device prefix sum), small-small and small-wall collision as a
// gather, and integration with an external force buffer.
#pragma once

#include <CL/opencl.hpp>
#include <vector>

#include "host/cl_prefix_sum.h"
#include "host/cl_runtime.h"
#include "cl/bodies.h"
#include "cl/integrate.h"
#include "cl/types.h"
#include "host/large_contact.h"
#include "host/modes.h"
#include "host/scene.h"
#include "host/state.h"

namespace hetsim {

// Bytes of device memory the pipeline needs, with or without neighbour lists.
unsigned long long small_pipeline_bytes(std::size_t particles, std::size_t cells, std::size_t walls, bool lists);

// Throws SceneError (field "small") when the scene's small particles would
// not fit the device's memory or its largest allocation.
void check_device_memory(const Scene& scene, const DeviceInfo& device);

// How the host reaches the small particles and the grid between the two
// synchronisations. shared: zero-copy buffers (CL_MEM_ALLOC_HOST_PTR),
// mapped into host memory and read and written in place. copy: device-only
// buffers, with explicit reads after sync 1 and an explicit write of the
// external force before sync 2.

// What the host sees between open_host_access() and close_host_access().
struct HostAccess {
  SmallGridView small;
  std::span<hs_float2> external_force;  // all zero where no large particle touches
  std::span<float> external_torque;     // likewise
};

// What the gpu mode's large pipeline (host/cl_large_pipeline.h) runs with:
// the small pipeline's device, context, in-order queue, launch log and
// program (small_pipeline.cl: the prefix sum, grid_scatter and sort_runs),
// its work-group size and its particle count. The references live as long
// as the small pipeline.
struct ClPipelineShare {
  const DeviceInfo& device;
  const cl::Context& context;
  cl::CommandQueue& queue;
  LaunchLog& log;
  const cl::Program& program;
  std::size_t group;
  std::size_t small_count;
};

// The small pipeline's buffers that the large kernels use in one step, after
// build_grid(): the current small state, the grid, the parameters, walls and
// bodies they read, and the external force and torque the large pipeline
// merges the reactions into. The current state alternates: take them afresh
// each step.
struct SmallBuffers {
  const cl::Buffer& position;
  const cl::Buffer& velocity;
  const cl::Buffer& angular_velocity;
  const cl::Buffer& ids;
  const cl::Buffer& cell_start;
  const cl::Buffer& cell_count;
  const cl::Buffer& cell_particles;
  const cl::Buffer& params;  // hs_small_params
  const cl::Buffer& walls;
  const cl::Buffer& shapes;
  const cl::Buffer& body_params;
  const cl::Buffer& body_sums;
  const cl::Buffer& external_force;  // written by the large pipeline
  const cl::Buffer& external_torque;  // likewise
};

// One small state's buffers on the device. A liquid's particles neither spin
// nor keep contacts: the fluid's pipeline has no rotation buffers (null).
struct SmallStateBuffers {
  const cl::Buffer& position;
  const cl::Buffer& velocity;
  const cl::Buffer* angle;
  const cl::Buffer* angular_velocity;
  const cl::Buffer* contacts;  // HS_SMALL_CONTACTS rows per slot
};

// The small particles' state between host and device (blocking), `count`
// particles: upload writes positions, velocities, ids and, where the buffers
// have them, angles, spins and contact rows; download reads all but the ids
// into `state` (resized; no spin and empty rows without rotation buffers).
// Shared with the fluid's pipeline (host/cl_fluid_pipeline.h).
void upload_small_state(LaunchLog& log, const SmallStateBuffers& buffers, const cl::Buffer& ids,
                        const SmallState& state, std::size_t count);
void download_small_state(LaunchLog& log, const SmallStateBuffers& buffers, SmallState& state, std::size_t count);

class ClSmallPipeline {
 public:
  // profiling: time every device command with events (see launch_log()).
  ClSmallPipeline(const DeviceInfo& device, const hs_grid& grid, std::size_t particle_count,
                  std::size_t wall_count, bool profiling = false, MemoryMode memory = MemoryMode::copy);
  // The grid, count and wall count in `params` must match the constructor's.

  void upload(const SmallState& state);
  void download(SmallState& state);  // the current state, all but the ids
  void set_walls(const std::vector<hs_wall>& walls);
  // The rigid bodies' shapes for this step, and zeroed reaction sums (HS_BODY_SUM_WORDS
  // words per body, see hs_add_body_forces). Without a call, no shapes.
  void set_bodies(const BodyContacts& bodies, std::size_t body_count);
  // Enqueues a read of the reaction sums of the kernels enqueued so far
  // (non-blocking: `out` must live until the returned event completes).
  cl::Event read_body_sums(std::vector<unsigned int>& out);

  // Phases of a step, enqueued in order on the pipeline's queue.
  void set_params(const hs_small_params& params);
  void build_grid();
  // Small-small, small-wall and small-body forces. With neighbour lists
  // (params.list_reach > 0) it rebuilds them first where the last step
  // outgrew them, or nothing is known of them (an upload, a new order).
  void collide();
  // After build_grid(): waits for it (the first synchronisation) and gives
  // the host the current positions, velocities, spins, ids and grid, and the
  // external force and torque buffers to fill. Only kernels that neither
  // write those buffers nor read the external loads may run until
  // close_host_access().
  HostAccess open_host_access();
  // Hands the external force and torque to the device (before integrate()).
  void close_host_access();
  MemoryMode memory() const { return memory_; }

  // Z-order sorting. The current positions for the CPU to sort (mapped in
  // shared mode, read back in copy mode), valid until release_positions();
  // only kernels that do not write them may run meanwhile.
  std::span<const hs_float2> positions_for_host();
  void release_positions();
  // Enqueues the new order (slot k takes the particle of slot order[k]).
  void apply_order(const std::vector<std::uint32_t>& order);
  void integrate();  // after collide()
  // Waits for the step; returns the collision's and the integration's status
  // (HS_NO_FAILURE when all is well) and fills the grid's outside counters.
  unsigned int finish(int& outside_count, int& first_outside);
  // Makes the integrated state current (after a successful finish).
  void commit();
  // How many times collide() has built the neighbour lists.
  long long list_builds() const { return list_builds_; }
  // Whether this step's collide() will build them (known once the step's
  // order and parameters are set).
  // Without particles there is nothing to build, ever.
  bool lists_to_build() const { return lists_on() && count_ > 0 && !lists_valid_; }

  // The grid as built on the device (blocking). The copy mode's host access
  // leaves out cell_of, which large-small collision does not read.
  void read_grid(CellGrid& grid, bool with_cell_of = true);
  cl::CommandQueue& queue() { return queue_; }
  LaunchLog& launch_log() { return log_; }
  const DeviceInfo& device() const { return device_; }

  // The hand-off to the gpu mode's large pipeline: what it runs with, and
  // the buffers of this step.
  ClPipelineShare share() { return {device_, context_, queue_, log_, program_, group_, count_}; }
  SmallBuffers buffers() const {
    return {position_[current_], velocity_[current_], angular_velocity_[current_], ids_, cell_start_,
            cell_count_, cell_particles_, params_, walls_, shapes_, body_params_, body_sums_, external_force_,
            external_torque_};
  }

 private:
  SmallStateBuffers state_buffers(int which) const {
    return {position_[which], velocity_[which], &angle_[which], &angular_velocity_[which], &contacts_[which]};
  }

  cl::Buffer make_buffer(std::size_t bytes, bool host_visible) const;
  template <class T>
  std::span<T> map(const cl::Buffer& buffer, std::size_t count, cl_map_flags flags);

  DeviceInfo device_;
  MemoryMode memory_;
  cl::Context context_;
  cl::CommandQueue queue_;
  cl::Program program_;
  LaunchLog log_;
  hs_grid grid_;
  std::size_t count_, cells_;
  std::size_t group_;
  ClPrefixSum scan_;

  // [current], [1 - current]: double-buffered
  cl::Buffer position_[2], velocity_[2], angle_[2], angular_velocity_[2], contacts_[2];
  cl::Buffer ids_, ids_spare_;  // id of the particle in each slot
  cl::Buffer order_;
  std::vector<std::uint32_t> order_host_;
  void* mapped_positions_ = nullptr;
  int current_ = 0;
  cl::Buffer force_, torque_, external_force_, external_torque_, walls_;
  cl::Buffer shapes_, body_params_, body_sums_, runs_;
  std::size_t shape_capacity_ = 1, body_capacity_ = 1, run_capacity_ = 1;
  std::vector<hs_body_shape> shapes_host_;
  std::vector<hs_cell_run> runs_host_;
  hs_body_params body_params_host_{};
  // Host memory read by non-blocking writes: it must outlive the enqueue.
  const cl_int outside_init_[2] = {0, 0x7fffffff};  // count, lowest index
  std::vector<hs_wall> walls_host_;
  // Host side of the host access: mapped pointers (shared) or copies (copy).
  std::vector<std::pair<cl::Buffer, void*>> mapped_;
  SmallState host_small_;
  CellGrid host_cells_;
  std::vector<hs_float2> host_external_force_;
  std::vector<float> host_external_torque_;
  hs_small_params params_host_{};
  cl::Buffer params_;
  cl::Buffer cell_of_, rank_, cell_count_, cell_start_, cell_particles_, outside_, status_;

  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer> assign_;
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl_int, cl::Buffer> scatter_;
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl_int, cl_int, cl::Buffer, cl::Buffer> sort_cells_;
  cl::KernelFunctor<cl::Buffer, cl_int, cl_int, cl::Buffer> grid_rows_;
  // Row window: only cells of rows [window_first_row_, window_last_row_) are
  // counted, scanned and sorted; every other cell holds count 0 and start 0
  // (an empty run wherever it is read). The window is the rows that held
  // particles in the last step, one row wider on each side: no particle
  // moves farther than its radius (half a cell) in a step, or the step is a
  // blow-up. After an upload, or when a particle was outside the grid, it is
  // the whole grid.
  static constexpr int kRowChunk = 32;
  std::size_t window_first_row_ = 0, window_last_row_ = 0;
  std::size_t cleared_first_ = 0, cleared_last_ = 0;  // the cells the last build may have written
  cl::Buffer rows_;  // grid_rows' lowest and highest occupied cell per chunk
  std::vector<cl_int> rows_host_;
  void set_full_window();
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer>
      collide_;
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl_int, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer>
      collide_bodies_;
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer>
      integrate_;
  // Neighbour lists (cl/neighbours.h), made at the first step that uses them.
  cl::Buffer list_, list_count_, list_origin_, outgrown_;
  bool lists_valid_ = false;        // the lists serve the current state
  bool next_lists_valid_ = false;   // ... and the integrated one (finish)
  cl_uint outgrown_host_ = 0;
  long long list_builds_ = 0;
  bool lists_on() const { return params_host_.list_reach > 0.0f; }
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer>
      build_lists_;
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer,
                    cl::Buffer>
      collide_listed_;
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer> mark_outgrown_;
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl_int, cl::Buffer, cl::Buffer, cl::Buffer> permute_;
  cl::KernelFunctor<cl::Buffer, cl::Buffer, cl::Buffer, cl::Buffer, cl_int, cl::Buffer, cl::Buffer, cl::Buffer>
      permute_rotation_;
};

}  // namespace hetsim
