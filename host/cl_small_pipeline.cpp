#include "host/cl_small_pipeline.h"

#include <algorithm>
#include <cstdio>
#include <limits>

#include "cl/neighbours.h"
#include "host/errors.h"

namespace hetsim {
namespace {

std::string mib(unsigned long long bytes) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.1f MiB", double(bytes) / (1024.0 * 1024.0));
  return buffer;
}

}  // namespace

void check_device_memory(const Scene& scene, const DeviceInfo& device) {
  const hs_grid grid = make_small_grid(scene);
  const std::size_t cells = std::size_t(grid.nx) * std::size_t(grid.ny);
  const bool lists = !scene.fluid && scene.neighbour_skin.value_or(kDefaultNeighbourSkin) > 0.0f;
  const unsigned long long need = small_pipeline_bytes(scene.small.size(), cells, 16, lists);
  const unsigned long long largest = std::max<unsigned long long>(
      {4ull * sizeof(hs_float2) * scene.small.size(), 4ull * cells,
       HS_SMALL_CONTACTS * sizeof(hs_contact) * scene.small.size()});
  if (need > device.global_memory || largest > device.max_allocation) {
    throw SceneError(scene.source, "small", std::to_string(scene.small.size()) + " particles",
                     "needs " + mib(need) + " of device memory (largest buffer " + mib(largest) +
                         "); device '" + device.name + "' has " + mib(device.global_memory) +
                         " (largest allocation " + mib(device.max_allocation) +
                         "). Use fewer particles or another --device.");
  }
}

unsigned long long small_pipeline_bytes(std::size_t particles, std::size_t cells, std::size_t walls, bool lists) {
  const unsigned long long per_particle = 4 * sizeof(hs_float2)    // position, velocity, twice
                                          + 4 * sizeof(cl_float)   // angle, spin, twice
                                          + 2 * HS_SMALL_CONTACTS * sizeof(hs_contact)  // contact rows, twice
                                          + 2 * sizeof(hs_float2)  // force, external force
                                          + 2 * sizeof(cl_float)   // torque, external torque
                                          + 2 * sizeof(cl_int)     // ids, twice
                                          + 3 * sizeof(cl_uint)    // cell, rank, cell list
                                          + (lists ? (HS_LIST_WIDTH + 1) * sizeof(cl_uint) + sizeof(hs_float2) : 0);
  const unsigned long long per_cell = 2 * sizeof(cl_uint) + 1;  // count, start, scan levels
  return particles * per_particle + cells * per_cell + walls * sizeof(hs_wall) + 64;
}

ClSmallPipeline::ClSmallPipeline(const DeviceInfo& device, const hs_grid& grid,
                                 std::size_t particle_count, std::size_t wall_count, bool profiling,
                                 MemoryMode memory)
    : device_(device),
      memory_(memory),
      context_(device.device),
      queue_(context_, device.device,
             cl_command_queue_properties(profiling || Trace::instance().enabled() ? CL_QUEUE_PROFILING_ENABLE : 0)),
      program_(build_program(context_, device, "small_pipeline.cl")),
      log_(queue_, profiling || Trace::instance().enabled()),
      grid_(grid),
      count_(particle_count),
      cells_(std::size_t(grid.nx) * std::size_t(grid.ny)),
      group_(pick_group_size(device.device, 256)),
      scan_(context_, program_, device.device, cells_),
      assign_(program_, "grid_assign"),
      scatter_(program_, "grid_scatter"),
      sort_cells_(program_, "grid_sort_cells"),
      grid_rows_(program_, "grid_rows"),
      collide_(program_, "collide_small"),
      collide_bodies_(program_, "collide_bodies_small"),
      integrate_(program_, "integrate_small"),
      build_lists_(program_, "build_small_lists"),
      collide_listed_(program_, "collide_small_listed"),
      mark_outgrown_(program_, "mark_outgrown_lists"),
      permute_(program_, "permute_small"),
      permute_rotation_(program_, "permute_small_rotation") {
  const std::size_t vec_bytes = count_ * sizeof(hs_float2), scalar_bytes = count_ * sizeof(cl_float);
  // What the host reads or writes between the synchronisations is host-visible
  // in shared mode; the rest is device-only in both modes.
  for (int b = 0; b < 2; ++b) {
    position_[b] = make_buffer(vec_bytes, true);
    velocity_[b] = make_buffer(vec_bytes, true);
    angle_[b] = device_buffer(context_, scalar_bytes);
    angular_velocity_[b] = make_buffer(scalar_bytes, true);
    contacts_[b] = device_buffer(context_, count_ * HS_SMALL_CONTACTS * sizeof(hs_contact));
  }
  ids_ = make_buffer(count_ * sizeof(cl_int), true);  // the two swap: both host-visible
  ids_spare_ = make_buffer(count_ * sizeof(cl_int), true);
  order_ = device_buffer(context_, count_ * sizeof(cl_uint));
  force_ = device_buffer(context_, vec_bytes);
  torque_ = device_buffer(context_, scalar_bytes);
  external_force_ = make_buffer(vec_bytes, true);
  external_torque_ = make_buffer(scalar_bytes, true);
  log_.fill("clear_external_force", external_force_, cl_float(0.0f), 0, std::max<std::size_t>(vec_bytes, 4));
  log_.fill("clear_external_torque", external_torque_, cl_float(0.0f), 0, std::max<std::size_t>(scalar_bytes, 4));
  walls_ = device_buffer(context_, std::max<std::size_t>(wall_count, 1) * sizeof(hs_wall));
  shapes_ = device_buffer(context_, sizeof(hs_body_shape));
  body_sums_ = device_buffer(context_, HS_BODY_SUM_WORDS * sizeof(cl_uint));
  runs_ = device_buffer(context_, sizeof(hs_cell_run));
  body_params_ = cl::Buffer(context_, CL_MEM_READ_ONLY, sizeof(hs_body_params));
  log_.write("write_body_params", body_params_, true, 0, sizeof body_params_host_, &body_params_host_);
  cell_of_ = device_buffer(context_, count_ * sizeof(cl_int));
  rank_ = device_buffer(context_, count_ * sizeof(cl_uint));
  cell_particles_ = make_buffer(count_ * sizeof(cl_uint), true);
  cell_count_ = make_buffer(cells_ * sizeof(cl_uint), true);
  cell_start_ = make_buffer(cells_ * sizeof(cl_uint), true);
  host_external_force_.assign(count_, hs_float2{0.0f, 0.0f});
  host_external_torque_.assign(count_, 0.0f);
  outside_ = device_buffer(context_, 2 * sizeof(cl_int));
  status_ = device_buffer(context_, sizeof(cl_uint));
  params_ = cl::Buffer(context_, CL_MEM_READ_ONLY, sizeof(hs_small_params));
  rows_ = device_buffer(context_, 2 * ((count_ + kRowChunk - 1) / kRowChunk) * sizeof(cl_int));
  set_full_window();
  params_host_.grid = grid_;
  params_host_.count = int(count_);
  set_params(params_host_);
}

cl::Buffer ClSmallPipeline::make_buffer(std::size_t bytes, bool host_visible) const {
  const cl_mem_flags flags =
      CL_MEM_READ_WRITE | (host_visible && memory_ == MemoryMode::shared ? CL_MEM_ALLOC_HOST_PTR : 0);
  return cl::Buffer(context_, flags, std::max<std::size_t>(bytes, 4));
}

template <class T>
std::span<T> ClSmallPipeline::map(const cl::Buffer& buffer, std::size_t count, cl_map_flags flags) {
  void* p = log_.map("map_for_host", buffer, flags, std::max<std::size_t>(count * sizeof(T), 4));
  mapped_.emplace_back(buffer, p);
  return {static_cast<T*>(p), count};
}

HostAccess ClSmallPipeline::open_host_access() {
  HostAccess access;
  access.small.grid = grid_;
  if (memory_ == MemoryMode::shared) {
    ScopedSpan span("map the grid in place (waits for the grid build)", SpanKind::wait);
    // Blocking maps: each waits for the grid build (sync 1), then hands out
    // the buffer in place. The external force keeps its contents: the merge
    // rewrites only what changed.
    access.small.position = map<const hs_float2>(position_[current_], count_, CL_MAP_READ);
    access.small.velocity = map<const hs_float2>(velocity_[current_], count_, CL_MAP_READ);
    access.small.angular_velocity = map<const float>(angular_velocity_[current_], count_, CL_MAP_READ);
    access.small.id = map<const std::int32_t>(ids_, count_, CL_MAP_READ);
    access.small.cell_start = map<const unsigned int>(cell_start_, cells_, CL_MAP_READ);
    access.small.cell_count = map<const unsigned int>(cell_count_, cells_, CL_MAP_READ);
    access.small.cell_particles = map<const unsigned int>(cell_particles_, count_, CL_MAP_READ);
    access.external_force = map<hs_float2>(external_force_, count_, CL_MAP_READ | CL_MAP_WRITE);
    access.external_torque = map<float>(external_torque_, count_, CL_MAP_READ | CL_MAP_WRITE);
  } else {
    {
      ScopedSpan span("wait for the grid build", SpanKind::wait);
      queue_.finish();
    }
    ScopedSpan span("copy the grid to the host", SpanKind::copy);
    // What large-small contacts read: no angles, no contact rows.
    host_small_.position.resize(count_);
    host_small_.velocity.resize(count_);
    host_small_.angular_velocity.resize(count_);
    host_small_.id.resize(count_);
    if (count_ > 0) {
      log_.read("read_positions", position_[current_], false, 0, count_ * sizeof(hs_float2),
                host_small_.position.data());
      log_.read("read_velocities", velocity_[current_], false, 0, count_ * sizeof(hs_float2),
                host_small_.velocity.data());
      log_.read("read_spins", angular_velocity_[current_], false, 0, count_ * sizeof(cl_float),
                host_small_.angular_velocity.data());
      log_.read("read_ids", ids_, false, 0, count_ * sizeof(cl_int), host_small_.id.data());
    }
    read_grid(host_cells_, false);  // finishes the queue, the reads above with it
    access.small = view_of(host_small_, host_cells_);
    access.external_force = host_external_force_;
    access.external_torque = host_external_torque_;
  }
  return access;
}

void ClSmallPipeline::close_host_access() {
  if (memory_ == MemoryMode::shared) {
    ScopedSpan span("unmap", SpanKind::cpu);
    for (auto& [buffer, pointer] : mapped_) log_.unmap("unmap_for_device", buffer, pointer);
    mapped_.clear();
  } else {
    // Non-blocking (the host copy lives on): the device queue shows the copy.
    log_.write("copy the external force to the device", external_force_, false, 0,
               std::max<std::size_t>(count_ * sizeof(hs_float2), 4), host_external_force_.data(), SpanKind::copy);
    log_.write("copy the external torque to the device", external_torque_, false, 0,
               std::max<std::size_t>(count_ * sizeof(cl_float), 4), host_external_torque_.data(), SpanKind::copy);
  }
}

std::span<const hs_float2> ClSmallPipeline::positions_for_host() {
  if (memory_ == MemoryMode::shared) {
    mapped_positions_ = log_.map("map_positions_for_sort", position_[current_], CL_MAP_READ,
                                 std::max<std::size_t>(count_ * sizeof(hs_float2), 4));
    return {static_cast<const hs_float2*>(mapped_positions_), count_};
  }
  host_small_.position.resize(count_);  // the copy mode's round trip, part 1
  if (count_ > 0)
    log_.read("read_positions_for_sort", position_[current_], true, 0, count_ * sizeof(hs_float2),
              host_small_.position.data(), SpanKind::copy);
  return host_small_.position;
}

void ClSmallPipeline::release_positions() {
  if (mapped_positions_) log_.unmap("unmap_positions", position_[current_], mapped_positions_);
  mapped_positions_ = nullptr;
}

void ClSmallPipeline::apply_order(const std::vector<std::uint32_t>& order) {
  if (count_ == 0) return;
  order_host_ = order;  // read later by the non-blocking write (part 2 of the round trip)
  log_.write("write_order", order_, false, 0, count_ * sizeof(cl_uint), order_host_.data());
  const int next = 1 - current_;
  const cl::EnqueueArgs per_particle(queue_, cl::NDRange(round_up(count_, group_)), cl::NDRange(group_));
  log_.launch("permute_small", [&] { return permute_(per_particle, order_, position_[current_], velocity_[current_],
                       ids_, cl_int(count_), position_[next], velocity_[next], ids_spare_); });
  log_.launch("permute_small_rotation", [&] { return permute_rotation_(per_particle, order_, angle_[current_],
                       angular_velocity_[current_], contacts_[current_], cl_int(count_), angle_[next],
                       angular_velocity_[next], contacts_[next]); });
  current_ = next;
  std::swap(ids_, ids_spare_);
  lists_valid_ = lists_valid_ && is_identity_order(order);  // the lists hold slots
}

void ClSmallPipeline::set_params(const hs_small_params& params) {
  params_host_ = params;  // a non-blocking write reads the host memory later
  log_.write("write_small_params", params_, false, 0, sizeof params_host_, &params_host_);
}

void ClSmallPipeline::set_full_window() {
  window_first_row_ = 0;
  window_last_row_ = std::size_t(grid_.ny);
  cleared_first_ = 0;  // nothing known about the cell arrays: clear them all
  cleared_last_ = cells_;
}

void upload_small_state(LaunchLog& log, const SmallStateBuffers& buffers, const cl::Buffer& ids,
                        const SmallState& state, std::size_t count) {
  const std::size_t bytes = count * sizeof(hs_float2), scalar_bytes = count * sizeof(cl_float);
  if (bytes == 0) return;
  log.write("upload_positions", buffers.position, true, 0, bytes, state.position.data(), SpanKind::copy);
  log.write("upload_velocities", buffers.velocity, true, 0, bytes, state.velocity.data(), SpanKind::copy);
  log.write("upload_ids", ids, true, 0, count * sizeof(cl_int), state.id.data(), SpanKind::copy);
  if (!buffers.angle) return;
  log.write("upload_angles", *buffers.angle, true, 0, scalar_bytes, state.angle.data(), SpanKind::copy);
  log.write("upload_spins", *buffers.angular_velocity, true, 0, scalar_bytes, state.angular_velocity.data(),
            SpanKind::copy);
  log.write("upload_contacts", *buffers.contacts, true, 0, count * HS_SMALL_CONTACTS * sizeof(hs_contact),
            state.contacts.data(), SpanKind::copy);
}

void download_small_state(LaunchLog& log, const SmallStateBuffers& buffers, SmallState& state, std::size_t count) {
  state.position.resize(count);
  state.velocity.resize(count);
  if (!buffers.angle) {  // a liquid's particles
    state.angle.assign(count, 0.0f);
    state.angular_velocity.assign(count, 0.0f);
    state.contacts = empty_contact_table(count, HS_SMALL_CONTACTS);
  } else {
    state.angle.resize(count);
    state.angular_velocity.resize(count);
    state.contacts.resize(count * HS_SMALL_CONTACTS);
  }
  const std::size_t bytes = count * sizeof(hs_float2), scalar_bytes = count * sizeof(cl_float);
  if (bytes == 0) return;
  log.read("download_positions", buffers.position, !buffers.angle, 0, bytes, state.position.data());
  log.read("download_velocities", buffers.velocity, !buffers.angle, 0, bytes, state.velocity.data());
  if (!buffers.angle) return;
  log.read("download_angles", *buffers.angle, false, 0, scalar_bytes, state.angle.data());
  log.read("download_spins", *buffers.angular_velocity, false, 0, scalar_bytes, state.angular_velocity.data());
  log.read("download_contacts", *buffers.contacts, true, 0, count * HS_SMALL_CONTACTS * sizeof(hs_contact),
           state.contacts.data());
}

void ClSmallPipeline::upload(const SmallState& state) {
  set_full_window();
  lists_valid_ = false;
  upload_small_state(log_, state_buffers(current_), ids_, state, count_);
}

void ClSmallPipeline::download(SmallState& state) { download_small_state(log_, state_buffers(current_), state, count_); }

void ClSmallPipeline::set_walls(const std::vector<hs_wall>& walls) {
  if (walls.empty()) return;
  walls_host_ = walls;  // a non-blocking write reads the host memory later
  log_.write("write_walls", walls_, false, 0, walls_host_.size() * sizeof(hs_wall), walls_host_.data());
}

void ClSmallPipeline::set_bodies(const BodyContacts& bodies, std::size_t body_count) {
  const std::span<const hs_body_shape> shapes = bodies.shapes;
  if (shapes.empty() && body_params_host_.shape_count == 0) return;  // no bodies, as in the last step
  // The counts are fixed for a run: the buffers grow once.
  if (shapes.size() > shape_capacity_) {
    shape_capacity_ = shapes.size();
    shapes_ = device_buffer(context_, shape_capacity_ * sizeof(hs_body_shape));
  }
  if (body_count > body_capacity_) {
    body_capacity_ = body_count;
    body_sums_ = device_buffer(context_, HS_BODY_SUM_WORDS * body_capacity_ * sizeof(cl_uint));
  }
  if (bodies.runs.size() > run_capacity_) {  // grows with the bodies' reach; never shrinks
    run_capacity_ = bodies.runs.size();
    runs_ = device_buffer(context_, run_capacity_ * sizeof(hs_cell_run));
  }
  shapes_host_.assign(shapes.begin(), shapes.end());  // non-blocking writes read the host memory later
  runs_host_.assign(bodies.runs.begin(), bodies.runs.end());
  if (!runs_host_.empty())
    log_.write("write_cell_runs", runs_, false, 0, runs_host_.size() * sizeof(hs_cell_run), runs_host_.data());
  body_params_host_ = bodies.params;
  body_params_host_.shape_count = int(shapes.size());
  if (!shapes.empty())
    log_.write("write_shapes", shapes_, false, 0, shapes.size() * sizeof(hs_body_shape), shapes_host_.data());
  log_.write("write_body_params", body_params_, false, 0, sizeof body_params_host_, &body_params_host_);
  log_.fill("clear_body_sums", body_sums_, cl_uint(0), 0, HS_BODY_SUM_WORDS * body_capacity_ * sizeof(cl_uint));
}

cl::Event ClSmallPipeline::read_body_sums(std::vector<unsigned int>& out) {
  out.resize(HS_BODY_SUM_WORDS * body_capacity_);
  return log_.read("read_body_sums", body_sums_, false, 0, out.size() * sizeof(cl_uint), out.data());
}

void ClSmallPipeline::build_grid() {
  if (count_ == 0) return;  // no small particles: nothing to enqueue
  log_.write("reset_outside", outside_, false, 0, sizeof outside_init_, outside_init_);
  // Only the cells the last build wrote can be nonzero: clear those.
  const std::size_t first = window_first_row_ * std::size_t(grid_.nx), last = window_last_row_ * std::size_t(grid_.nx);
  if (cleared_last_ > cleared_first_) {
    const std::size_t offset = cleared_first_ * sizeof(cl_uint), bytes = (cleared_last_ - cleared_first_) * sizeof(cl_uint);
    log_.fill("clear_cell_counts", cell_count_, cl_uint(0), offset, bytes);
    log_.fill("clear_cell_starts", cell_start_, cl_uint(0), offset, bytes);
  }
  cleared_first_ = first;
  cleared_last_ = last;
  const cl::NDRange per_particle(round_up(count_, group_)), local(group_);
  log_.launch("grid_assign", [&] { return assign_(cl::EnqueueArgs(queue_, per_particle, local), position_[current_],
                                     ids_, params_, cell_of_, rank_, cell_count_, outside_); });
  const std::size_t chunks = (count_ + kRowChunk - 1) / kRowChunk;
  log_.launch("grid_rows", [&] { return grid_rows_(cl::EnqueueArgs(queue_, cl::NDRange(round_up(chunks, group_)), local),
                                   cell_of_, cl_int(count_), cl_int(kRowChunk), rows_); });
  scan_.run(queue_, cell_count_, cell_start_, last - first, log_, first);
  log_.launch("grid_scatter", [&] { return scatter_(cl::EnqueueArgs(queue_, per_particle, local), cell_of_, rank_,
                                       cell_start_, cl_int(count_), cell_particles_); });
  log_.launch("grid_sort_cells", [&] { return sort_cells_(cl::EnqueueArgs(queue_, cl::NDRange(round_up(last - first, group_)), local),
                          cell_start_, cell_count_, cl_int(first), cl_int(last - first), ids_, cell_particles_); });
}

void ClSmallPipeline::collide() {
  if (count_ == 0) return;  // no small particles: nothing to enqueue
  // The status collects the collision's failures (a full contact row) and the integration's.
  log_.fill("clear_small_status", status_, cl_uint(HS_NO_FAILURE), 0, sizeof(cl_uint));
  const int next = 1 - current_;
  const cl::EnqueueArgs per_particle(queue_, cl::NDRange(round_up(count_, group_)), cl::NDRange(group_));
  if (lists_on()) {
    if (!outgrown_()) {  // made last: all four exist once it does
      list_ = device_buffer(context_, count_ * HS_LIST_WIDTH * sizeof(cl_uint));
      list_count_ = device_buffer(context_, count_ * sizeof(cl_uint));
      list_origin_ = device_buffer(context_, count_ * sizeof(hs_float2));
      outgrown_ = device_buffer(context_, sizeof(cl_uint));
    }
    if (!lists_valid_) {
      ++list_builds_;
      log_.launch("build_small_lists", [&] { return build_lists_(per_particle, position_[current_], cell_of_,
                           cell_start_, cell_count_, cell_particles_, params_, list_, list_count_, list_origin_); });
    }
    log_.launch("collide_small_listed", [&] { return collide_listed_(per_particle, position_[current_],
                         velocity_[current_], angular_velocity_[current_], ids_, cell_of_, cell_start_, cell_count_,
                         cell_particles_, walls_, params_, list_, list_count_, contacts_[current_], contacts_[next],
                         force_, torque_, status_); });
  } else {
    log_.launch("collide_small", [&] { return collide_(per_particle,
                         position_[current_], velocity_[current_], angular_velocity_[current_], ids_, cell_of_,
                         cell_start_, cell_count_, cell_particles_, walls_, params_, contacts_[current_],
                         contacts_[next], force_, torque_, status_); });
  }
  if (body_params_host_.shape_count > 0 && !runs_host_.empty())
    log_.launch("collide_bodies_small", [&] {
      return collide_bodies_(cl::EnqueueArgs(queue_, cl::NDRange(runs_host_.size() * HS_RUN_LANES),
                                             cl::NDRange(HS_RUN_LANES)),
                             position_[current_], velocity_[current_], angular_velocity_[current_], ids_,
                             cell_start_, cell_count_, cell_particles_, runs_, cl_int(runs_host_.size()), params_,
                             shapes_, body_params_, body_sums_, contacts_[current_], contacts_[next], force_,
                             torque_, status_);
    });
}

void ClSmallPipeline::read_grid(CellGrid& grid, bool with_cell_of) {
  grid.grid = grid_;
  if (count_ == 0) {  // nothing was built
    grid.cell_of.clear();
    grid.cell_particles.clear();
    grid.cell_start.assign(cells_, 0u);
    grid.cell_count.assign(cells_, 0u);
    grid.outside_count = 0;
    grid.first_outside = -1;
    return;
  }
  grid.cell_of.resize(with_cell_of ? count_ : 0);
  grid.cell_start.resize(cells_);
  grid.cell_count.resize(cells_);
  grid.cell_particles.resize(count_);
  cl_int outside[2];
  log_.read("read_outside", outside_, false, 0, sizeof outside, outside);
  log_.read("read_cell_starts", cell_start_, false, 0, cells_ * sizeof(cl_uint), grid.cell_start.data());
  log_.read("read_cell_counts", cell_count_, false, 0, cells_ * sizeof(cl_uint), grid.cell_count.data());
  if (with_cell_of) log_.read("read_cells_of", cell_of_, false, 0, count_ * sizeof(cl_int), grid.cell_of.data());
  log_.read("read_cell_particles", cell_particles_, false, 0, count_ * sizeof(cl_uint), grid.cell_particles.data());
  queue_.finish();
  grid.outside_count = outside[0];
  grid.first_outside = outside[0] > 0 ? outside[1] : -1;
  // The list holds only the particles inside the grid.
  grid.cell_particles.resize(count_ - std::size_t(outside[0]));
}

void ClSmallPipeline::integrate() {
  if (count_ == 0) return;  // no small particles: nothing to enqueue
  const int next = 1 - current_;
  log_.launch("integrate_small", [&] { return integrate_(cl::EnqueueArgs(queue_, cl::NDRange(round_up(count_, group_)), cl::NDRange(group_)),
                         position_[current_], velocity_[current_], angle_[current_], angular_velocity_[current_],
                         force_, torque_, external_force_, external_torque_, ids_, params_,
                         position_[next], velocity_[next], angle_[next], angular_velocity_[next], status_); });
  if (lists_on()) {
    log_.fill("clear_outgrown", outgrown_, cl_uint(0), 0, sizeof(cl_uint));
    log_.launch("mark_outgrown_lists", [&] { return mark_outgrown_(cl::EnqueueArgs(queue_, cl::NDRange(round_up(count_, group_)),
                         cl::NDRange(group_)), position_[next], list_origin_, params_, outgrown_); });
  }
}

unsigned int ClSmallPipeline::finish(int& outside_count, int& first_outside) {
  outside_count = 0;
  first_outside = -1;
  if (count_ == 0) {  // nothing to integrate: the step's writes (walls, parameters) end it
    queue_.finish();
    log_.end_step(trace_now_ns());
    return HS_NO_FAILURE;
  }
  ScopedSpan span("wait for the device", SpanKind::wait);
  cl_uint status = 0;
  cl_int outside[2];
  rows_host_.resize(2 * ((count_ + kRowChunk - 1) / kRowChunk));
  log_.read("read_outside", outside_, false, 0, sizeof outside, outside);
  log_.read("read_occupied_rows", rows_, false, 0, rows_host_.size() * sizeof(cl_int), rows_host_.data());
  if (lists_on()) log_.read("read_outgrown", outgrown_, false, 0, sizeof outgrown_host_, &outgrown_host_);
  log_.read("read_small_status", status_, true, 0, sizeof status, &status);
  outside_count = outside[0];
  // The lists serve the integrated state unless a particle outgrew them, or
  // one was outside the grid (which the lists' build could not see).
  next_lists_valid_ = lists_on() && outgrown_host_ == 0 && outside_count == 0;
  lists_valid_ = false;  // until commit(), which keeps the state they serve (a failed step commits twice: back)
  first_outside = outside[0] > 0 ? outside[1] : -1;
  // The next step's row window (see window_first_row_), from the rows of
  // the lowest and highest occupied cell.
  cl_int lowest = std::numeric_limits<cl_int>::max(), highest = -1;
  for (std::size_t k = 0; k < rows_host_.size(); k += 2) {
    lowest = std::min(lowest, rows_host_[k]);
    highest = std::max(highest, rows_host_[k + 1]);
  }
  const std::size_t nx = std::size_t(grid_.nx);
  const std::size_t lo = highest >= 0 ? std::size_t(lowest) / nx : std::size_t(grid_.ny);
  const std::size_t hi = highest >= 0 ? std::size_t(highest) / nx + 1 : 0;
  if (lo < hi && (lo < window_first_row_ || hi > window_last_row_))
    throw Error("internal error: a small particle was outside the grid's row window (rows " + std::to_string(lo) + ".." +
                std::to_string(hi) + ", window " + std::to_string(window_first_row_) + ".." +
                std::to_string(window_last_row_) + "); please report it with the scene");
  if (outside_count > 0 || lo >= hi) {
    window_first_row_ = 0;
    window_last_row_ = std::size_t(grid_.ny);
  } else {
    window_first_row_ = lo > 0 ? lo - 1 : 0;
    window_last_row_ = std::min(std::size_t(grid_.ny), hi + 1);
  }
  log_.end_step(trace_now_ns());
  return status;
}

void ClSmallPipeline::commit() {
  current_ = 1 - current_;
  lists_valid_ = next_lists_valid_;
}

}  // namespace hetsim
