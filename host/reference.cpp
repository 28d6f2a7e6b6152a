#include "host/reference.h"

#include <algorithm>

#include "cl/gather.h"
#include "cl/grid.h"
#include "cl/integrate.h"
#include "host/large_contact.h"
#include "host/physics.h"

namespace hetsim {

SmallState initial_small_state(const Scene& scene) {
  SmallState s;
  for (std::size_t i = 0; i < scene.small.size(); ++i) {
    const SmallParticle& p = scene.small[i];
    s.position.push_back({p.x, p.y});
    s.velocity.push_back({p.vx, p.vy});
    s.id.push_back(std::int32_t(i));
  }
  s.angle.assign(scene.small.size(), 0.0f);
  s.angular_velocity.assign(scene.small.size(), 0.0f);
  s.contacts = empty_contact_table(scene.small.size(), HS_SMALL_CONTACTS);
  return s;
}

LargeState initial_large_state(const Scene& scene) {
  LargeState s;
  for (const LargeParticle& p : scene.large) {
    s.position.push_back({p.x, p.y});
    s.velocity.push_back({p.vx, p.vy});
    s.radius.push_back(p.radius);
  }
  s.angle.assign(scene.large.size(), 0.0f);
  s.angular_velocity.assign(scene.large.size(), 0.0f);
  s.contacts = empty_contact_table(scene.large.size(), std::size_t(large_contact_table_width(scene)));
  return s;
}

std::vector<hs_contact> empty_contact_table(std::size_t rows, std::size_t width) {
  return std::vector<hs_contact>(rows * width, hs_contact{HS_NO_CONTACT, 0.0f, 0.0f});
}

void clear_past_row_ends(std::vector<hs_contact>& table, std::size_t width) {
  if (width == 0) return;  // a scene without large particles has no large table
  for (std::size_t row = 0; row + width <= table.size(); row += width) {
    std::size_t k = 0;
    while (k < width && table[row + k].key != HS_NO_CONTACT) ++k;
    for (; k < width; ++k) table[row + k] = hs_contact{HS_NO_CONTACT, 0.0f, 0.0f};
  }
}

void build_grid_reference(const hs_grid& grid, std::span<const hs_float2> position, std::span<const std::int32_t> id,
                          CellGrid& out) {
  const std::size_t cells = std::size_t(grid.nx) * std::size_t(grid.ny);
  out.grid = grid;
  out.cell_of.assign(position.size(), -1);
  out.cell_count.assign(cells, 0u);
  out.cell_start.assign(cells, 0u);
  out.outside_count = 0;
  out.first_outside = -1;
  // No row window and no version: whatever was kept for this memory's last
  // grid (the cpu build's window, an update's changed cells) is not of this one.
  out.window_first = out.window_last = 0;
  out.version = out.updated_from = 0;
  out.changed.clear();
  for (std::size_t i = 0; i < position.size(); ++i) {
    const int c = hs_cell_index(grid, position[i]);
    out.cell_of[i] = c;
    if (c < 0) {
      ++out.outside_count;
      if (out.first_outside < 0 || id[i] < out.first_outside) out.first_outside = id[i];
      continue;
    }
    ++out.cell_count[std::size_t(c)];
  }
  unsigned int running = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    out.cell_start[c] = running;
    running += out.cell_count[c];
  }
  out.cell_particles.assign(running, 0u);
  std::vector<unsigned int> cursor = out.cell_start;
  for (std::size_t i = 0; i < position.size(); ++i) {
    if (out.cell_of[i] >= 0) out.cell_particles[cursor[std::size_t(out.cell_of[i])]++] = unsigned(i);
  }
  sort_cells_by_id(id, out);
}

void sort_cells_by_id(std::span<const std::int32_t> id, CellGrid& grid) {
  for (std::size_t c = 0; c < grid.cell_count.size(); ++c) {
    if (grid.cell_count[c] < 2) continue;
    unsigned int* first = grid.cell_particles.data() + grid.cell_start[c];
    std::sort(first, first + grid.cell_count[c], [&](unsigned int a, unsigned int b) { return id[a] < id[b]; });
  }
}

namespace {
unsigned int overflow_failure(const hs_disk_sum& sum, unsigned int id) {
  return sum.rows.overflow ? hs_failure(id, HS_STEP_CONTACTS_FULL) : HS_NO_FAILURE;
}
}  // namespace

unsigned int small_forces_reference(const SmallState& small, std::vector<hs_contact>& next_contacts,
                                    const CellGrid& grid, std::span<const hs_wall> walls, const BodyContacts& bodies,
                                    const hs_small_params& params, Loads& out) {
  out.resize(small.position.size());
  unsigned int failure = HS_NO_FAILURE;
  for (int i = 0; i < params.count; ++i) {
    const hs_disk_sum sum = hs_small_force(i, small.position.data(), small.velocity.data(),
                                           small.angular_velocity.data(), small.id.data(), grid.cell_of.data(),
                                           grid.cell_start.data(), grid.cell_count.data(), grid.cell_particles.data(),
                                           walls.data(), params, small.contacts.data(), next_contacts.data());
    out.force[std::size_t(i)] = sum.force;
    out.torque[std::size_t(i)] = sum.torque;
    failure = std::min(failure, overflow_failure(sum, unsigned(small.id[std::size_t(i)])));
  }
  for (const hs_cell_run& run : bodies.runs)
    failure = std::min(failure, add_body_forces_in_run(small, next_contacts, grid, bodies, params, run, out));
  return failure;
}

unsigned int add_body_forces_in_run(const SmallState& small, std::vector<hs_contact>& next_contacts,
                                    const CellGrid& grid, const BodyContacts& bodies, const hs_small_params& params,
                                    const hs_cell_run& run, Loads& out) {
  const SlotSpan slots = slots_of_run(grid, run);
  unsigned int failure = HS_NO_FAILURE;
  for (unsigned int s = slots.begin; s < slots.end; ++s) {
    const unsigned int j = grid.cell_particles[s];
    hs_disk_sum sum;
    sum.force = out.force[j];
    sum.torque = out.torque[j];
    sum.rows = hs_rows_resume(small.contacts.data(), next_contacts.data(), int(j), HS_SMALL_CONTACTS);
    bodies.add(sum, small.position[j], small.velocity[j], params.radius, small.angular_velocity[j], params.inv_mass);
    hs_rows_end(&sum.rows);
    out.force[j] = sum.force;
    out.torque[j] = sum.torque;
    failure = std::min(failure, overflow_failure(sum, unsigned(small.id[j])));
  }
  return failure;
}

SlotSpan slots_of_run(const CellGrid& grid, const hs_cell_run& run) {
  const std::size_t row = std::size_t(run.row) * std::size_t(grid.grid.nx);
  return {grid.cell_start[row + std::size_t(run.first)],
          grid.cell_start[row + std::size_t(run.last)] + grid.cell_count[row + std::size_t(run.last)]};
}

void large_forces_without_small_reference(const LargeState& large, std::vector<hs_contact>& next_contacts,
                                          std::span<const hs_wall> walls, const BodyContacts& bodies,
                                          const PhysicsParams& physics, std::vector<hs_disk_sum>& sums) {
  const std::size_t n = large.position.size();
  sums.resize(n);
  // The reference considers every other large particle (no broadphase).
  std::vector<std::size_t> everyone(n);
  for (std::size_t j = 0; j < n; ++j) everyone[j] = j;
  for (std::size_t i = 0; i < n; ++i) {
    sums[i] = large_sum_begin(i, large, next_contacts, physics);
    add_large_contacts_without_small(sums[i], i, large, everyone, walls, bodies, physics);
  }
}

void add_large_small_forces_reference(const LargeState& large, const SmallState& small, const CellGrid& grid,
                                      const PhysicsParams& physics, std::vector<hs_disk_sum>& sums,
                                      Loads& small_external) {
  small_external.assign_zero(small.position.size());
  const SmallGridView view = view_of(small, grid);
  for (std::size_t i = 0; i < large.position.size(); ++i) {
    add_large_small_contacts(sums[i], i, large, view, physics, [&](unsigned int j, hs_float2 fs, float torque) {
      small_external.force[j] -= fs;
      small_external.torque[j] += torque;
    });
  }
}

unsigned int loads_of(std::span<const hs_disk_sum> sums, Loads& out) {
  out.resize(sums.size());
  unsigned int failure = HS_NO_FAILURE;
  for (std::size_t i = 0; i != sums.size(); ++i) {
    out.force[i] = sums[i].force;
    out.torque[i] = sums[i].torque;
    failure = std::min(failure, overflow_failure(sums[i], unsigned(i)));
  }
  return failure;
}

}  // namespace hetsim
