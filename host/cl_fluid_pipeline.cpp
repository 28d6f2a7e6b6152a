#include "host/cl_fluid_pipeline.h"

#include <algorithm>
#include <utility>

#include "cl/integrate.h"
#include "host/cl_small_pipeline.h"

namespace hetsim {
namespace {

template <class... Args>
void set_args(cl::Kernel& kernel, const Args&... args) {
  cl_uint index = 0;
  (kernel.setArg(index++, args), ...);
}

}  // namespace

ClFluidPipeline::ClFluidPipeline(const DeviceInfo& device, FluidSetup setup, const hs_grid& small_grid,
                                 std::size_t particle_count, std::size_t wall_count, bool profiling,
                                 MemoryMode memory)
    : device_(device),
      memory_(memory),
      setup_(std::move(setup)),
      context_(device.device),
      queue_(context_, device.device,
             cl_command_queue_properties(profiling || Trace::instance().enabled() ? CL_QUEUE_PROFILING_ENABLE : 0)),
      grid_program_(build_program(context_, device, "small_pipeline.cl")),
      fluid_program_(build_program(context_, device, "fluid_pipeline.cl")),
      log_(queue_, profiling || Trace::instance().enabled()),
      count_(particle_count),
      cells_(std::size_t(setup_.params.grid.nx) * std::size_t(setup_.params.grid.ny)),
      wall_capacity_(std::max<std::size_t>(wall_count, 1)),
      group_(pick_group_size(device.device, 256)),
      scan_(context_, grid_program_, device.device, cells_),
      predict_(fluid_program_, "fluid_predict"),
      assign_(grid_program_, "grid_assign"),
      scatter_(grid_program_, "grid_scatter"),
      sort_cells_(grid_program_, "grid_sort_cells"),
      lambda_kernel_(fluid_program_, "fluid_lambda"),
      correct_(fluid_program_, "fluid_correct"),
      velocity_kernel_(fluid_program_, "fluid_velocity"),
      finish_(fluid_program_, "fluid_finish"),
      sph_density_(fluid_program_, "sph_density"),
      sph_force_(fluid_program_, "sph_force") {
  const std::size_t vec_bytes = std::max<std::size_t>(count_ * sizeof(hs_float2), 4);
  const std::size_t word_bytes = std::max<std::size_t>(count_ * sizeof(cl_uint), 4);
  for (int b = 0; b < 2; ++b) {
    position_[b] = make_state_buffer(vec_bytes);
    velocity_[b] = make_state_buffer(vec_bytes);
  }
  ids_ = device_buffer(context_, word_bytes);
  predicted_ = device_buffer(context_, vec_bytes);
  corrected_ = device_buffer(context_, vec_bytes);
  step_velocity_ = device_buffer(context_, vec_bytes);
  lambda_ = device_buffer(context_, word_bytes);
  density_ = device_buffer(context_, word_bytes);
  cell_of_ = device_buffer(context_, word_bytes);
  rank_ = device_buffer(context_, word_bytes);
  cell_particles_ = device_buffer(context_, word_bytes);
  cell_count_ = device_buffer(context_, std::max<std::size_t>(cells_ * sizeof(cl_uint), 4));
  cell_start_ = device_buffer(context_, std::max<std::size_t>(cells_ * sizeof(cl_uint), 4));
  grid_outside_ = device_buffer(context_, 2 * sizeof(cl_int));
  outside_ = device_buffer(context_, 2 * sizeof(cl_int));
  status_ = device_buffer(context_, sizeof(cl_uint));
  walls_ = device_buffer(context_, wall_capacity_ * sizeof(hs_wall));
  table_ = cl::Buffer(context_, CL_MEM_READ_ONLY, setup_.wall_table.size() * sizeof(float));
  log_.write("write_fluid_table", table_, true, 0, setup_.wall_table.size() * sizeof(float), setup_.wall_table.data());
  fluid_params_ = cl::Buffer(context_, CL_MEM_READ_ONLY, sizeof(hs_fluid_params));
  grid_params_ = cl::Buffer(context_, CL_MEM_READ_ONLY, sizeof(hs_small_params));
  small_params_ = cl::Buffer(context_, CL_MEM_READ_ONLY, sizeof(hs_small_params));
  // grid_assign reads the grid and the count of its hs_small_params: the
  // fluid's grid here; fluid_finish counts the particles outside on the
  // small particles' grid, as the host stepper does.
  grid_params_host_.grid = setup_.params.grid;
  grid_params_host_.count = int(count_);
  small_params_host_.grid = small_grid;
  small_params_host_.count = int(count_);
  log_.write("write_fluid_grid_params", grid_params_, true, 0, sizeof grid_params_host_, &grid_params_host_);
  log_.write("write_fluid_small_params", small_params_, true, 0, sizeof small_params_host_, &small_params_host_);
  if (setup_.sph) {
    near_density_ = device_buffer(context_, word_bytes);
    sph_params_ = cl::Buffer(context_, CL_MEM_READ_ONLY, sizeof(hs_sph_params));
    log_.write("write_sph_params", sph_params_, true, 0, sizeof(hs_sph_params), &*setup_.sph);
  }
}

cl::Buffer ClFluidPipeline::make_state_buffer(std::size_t bytes) const {
  const cl_mem_flags flags = CL_MEM_READ_WRITE | (memory_ == MemoryMode::shared ? CL_MEM_ALLOC_HOST_PTR : 0);
  return cl::Buffer(context_, flags, bytes);
}

void ClFluidPipeline::upload(const SmallState& state) {
  upload_small_state(log_, position_[current_], velocity_[current_], ids_, state, count_);
}

void ClFluidPipeline::download(SmallState& state) {
  download_small_state(log_, position_[current_], velocity_[current_], state, count_);
}

void ClFluidPipeline::download_next(SmallState& state) {
  commit();
  download(state);
  commit();
}

void ClFluidPipeline::enqueue_step(std::span<const hs_wall> walls) {
  if (count_ == 0) return;
  walls_host_.assign(walls.begin(), walls.end());  // non-blocking writes read the host memory later
  if (walls_host_.size() > wall_capacity_) {
    wall_capacity_ = walls_host_.size();
    walls_ = device_buffer(context_, wall_capacity_ * sizeof(hs_wall));
  }
  if (!walls_host_.empty())
    log_.write("write_walls", walls_, false, 0, walls_host_.size() * sizeof(hs_wall), walls_host_.data());
  params_host_ = setup_.params;
  params_host_.count = int(count_);
  params_host_.wall_count = int(walls_host_.size());
  log_.write("write_fluid_params", fluid_params_, false, 0, sizeof params_host_, &params_host_);

  const cl::NDRange global = per_particle(), local(group_);
  const cl::Buffer& position = position_[current_];
  const cl::Buffer& velocity = velocity_[current_];
  const int next = 1 - current_;
  log_.fill("clear_small_status", status_, cl_uint(HS_NO_FAILURE), 0, sizeof(cl_uint));
  log_.write("reset_outside", outside_, false, 0, sizeof outside_init_, outside_init_);

  if (setup_.sph) {
    enqueue_grid(position, global, local);
    set_args(sph_density_, position, cell_of_, cell_start_, cell_count_, cell_particles_, walls_, table_,
             fluid_params_, sph_params_, density_, near_density_);
    run("sph_density", sph_density_, global, local);
    set_args(sph_force_, position, velocity, density_, near_density_, ids_, cell_of_, cell_start_, cell_count_,
             cell_particles_, walls_, table_, fluid_params_, sph_params_, small_params_, position_[next],
             velocity_[next], status_, outside_);
    run("sph_force", sph_force_, global, local);
  } else {
    enqueue_pbf(position, velocity, next, global, local);
  }
  log_.read("read_small_status", status_, false, 0, sizeof status_host_, &status_host_);
  log_.read("read_outside", outside_, false, 0, sizeof outside_host_, outside_host_);
  queue_.flush();
}

void ClFluidPipeline::run(const char* name, cl::Kernel& kernel, const cl::NDRange& global, const cl::NDRange& local) {
  log_.launch(name, [&] {
    cl::Event event;
    queue_.enqueueNDRangeKernel(kernel, cl::NullRange, global, local, nullptr, &event);
    return event;
  });
}

// The small pipeline's counting sort over every cell of the fluid's grid.
void ClFluidPipeline::enqueue_grid(const cl::Buffer& positions, const cl::NDRange& global,
                                   const cl::NDRange& local) {
  log_.write("reset_outside", grid_outside_, false, 0, sizeof outside_init_, outside_init_);
  log_.fill("clear_cell_counts", cell_count_, cl_uint(0), 0, cells_ * sizeof(cl_uint));
  set_args(assign_, positions, ids_, grid_params_, cell_of_, rank_, cell_count_, grid_outside_);
  run("grid_assign", assign_, global, local);
  scan_.run(queue_, cell_count_, cell_start_, cells_, log_);
  set_args(scatter_, cell_of_, rank_, cell_start_, cl_int(count_), cell_particles_);
  run("grid_scatter", scatter_, global, local);
  set_args(sort_cells_, cell_start_, cell_count_, cl_int(0), cl_int(cells_), ids_, cell_particles_);
  run("grid_sort_cells", sort_cells_, cl::NDRange(round_up(cells_, group_)), local);
}

void ClFluidPipeline::enqueue_pbf(const cl::Buffer& position, const cl::Buffer& velocity, int next,
                                  const cl::NDRange& global, const cl::NDRange& local) {
  set_args(predict_, position, velocity, fluid_params_, predicted_);
  run("fluid_predict", predict_, global, local);
  // The grid of the predicted positions.
  enqueue_grid(predicted_, global, local);

  for (int k = 0; k < setup_.params.iterations; ++k) {
    set_args(lambda_kernel_, predicted_, cell_of_, cell_start_, cell_count_, cell_particles_, walls_, table_, fluid_params_,
             lambda_, density_);
    run("fluid_lambda", lambda_kernel_, global, local);
    set_args(correct_, predicted_, position, lambda_, cell_of_, cell_start_, cell_count_, cell_particles_, walls_,
             table_, fluid_params_, corrected_);
    run("fluid_correct", correct_, global, local);
    std::swap(predicted_, corrected_);
  }

  set_args(velocity_kernel_, predicted_, position, fluid_params_, step_velocity_);
  run("fluid_velocity", velocity_kernel_, global, local);
  set_args(finish_, predicted_, step_velocity_, position, ids_, cell_of_, cell_start_, cell_count_,
           cell_particles_, walls_, table_, fluid_params_, small_params_, position_[next], velocity_[next], status_,
           outside_);
  run("fluid_finish", finish_, global, local);
}

unsigned int ClFluidPipeline::finish(int& outside_count, int& first_outside) {
  outside_count = 0;
  first_outside = -1;
  if (count_ == 0) {
    queue_.finish();
    log_.end_step(trace_now_ns());
    return HS_NO_FAILURE;
  }
  {
    ScopedSpan span("wait for the device", SpanKind::wait);
    queue_.finish();
  }
  outside_count = outside_host_[0];
  first_outside = outside_host_[0] > 0 ? outside_host_[1] : -1;
  log_.end_step(trace_now_ns());
  return status_host_;
}

}  // namespace hetsim
