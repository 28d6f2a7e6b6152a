/* Neighbour lists of the small particles, with a skin (docs/performance.md,
 * "Neighbour lists"). A list holds the particles within list_reach = 2 r +
 * skin of a particle when it was built; it serves every step until some
 * particle has moved more than 0.45 of the skin since (hs_list_outgrown;
 * half would be exact), so no pair that touches meanwhile can be missing. Walls and bodies are not
 * listed: they are searched every step.
 *
 * The results do not depend on the lists, nor on when they were built: the
 * listed gather keeps the touching entries that the grid path would visit
 * (those in the 3x3 block of cells, now) and adds them in the grid path's
 * order, ascending (cell index, id), so the sums and contact rows are the
 * grid path's to the last bit. */
#ifndef HS_CL_NEIGHBOURS_H
#define HS_CL_NEIGHBOURS_H

#include "cl/platform.h"
#include "cl/types.h"
#include "cl/contact.h"
#include "cl/grid.h"
#include "cl/gather.h"

/* Entries per particle: a dense bed holds 6 to 9 within 2 r + 0.4 r, up to
 * about 18 at the widest skin (2 r). A particle with more is served by the
 * grid (HS_LIST_UNUSABLE), so a list never drops a pair. */
#define HS_LIST_WIDTH 16
#define HS_LIST_UNUSABLE (HS_LIST_WIDTH + 1) /* list_count: the grid path serves this particle */

/* The most cells a list reaches beyond a particle's own: list_reach <= 2
 * cells (the skin is at most a small diameter). */
#define HS_LIST_BLOCK 2

/* The slots of the particles in the 5x5 block of cells around cell (cx,
 * cy) of the grid, one run per row, as hs_block_runs does for the 3x3
 * block. (From the coordinates, not the cell index: a clamp of cell % nx,
 * which the compiler knows is not negative, becomes an unsigned saturating
 * subtraction that Oclgrind cannot run.) */
HS_FN void hs_wide_block_runs(int cx, int cy, hs_grid g, HS_GLOBAL const unsigned int* cell_start,
                              HS_GLOBAL const unsigned int* cell_count, unsigned int* begin, unsigned int* end) {
  for (int k = 0; k < 2 * HS_LIST_BLOCK + 1; ++k) begin[k] = end[k] = 0u;
  int x0 = cx > HS_LIST_BLOCK ? cx - HS_LIST_BLOCK : 0;
  int x1 = cx + HS_LIST_BLOCK < g.nx ? cx + HS_LIST_BLOCK : g.nx - 1;
  for (int k = 0; k < 2 * HS_LIST_BLOCK + 1; ++k) {
    int y = cy - HS_LIST_BLOCK + k;
    if (y < 0 || y >= g.ny) continue;
    hs_row_run(y * g.nx, x0, x1, cell_start, cell_count, &begin[k], &end[k]);
  }
}

/* Builds particle i's list from this step's grid and records where i was
 * (origin). A particle outside the grid, or with more than HS_LIST_WIDTH
 * neighbours, is marked HS_LIST_UNUSABLE. */
HS_FN void hs_build_small_list(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const int* cell_of,
                               HS_GLOBAL const unsigned int* cell_start, HS_GLOBAL const unsigned int* cell_count,
                               HS_GLOBAL const unsigned int* cell_particles, hs_small_params p,
                               HS_GLOBAL unsigned int* list, HS_GLOBAL unsigned int* list_count,
                               HS_GLOBAL hs_float2* origin) {
  hs_float2 xi = position[i];
  origin[i] = xi;
  unsigned int begin[2 * HS_LIST_BLOCK + 1], end[2 * HS_LIST_BLOCK + 1];
  if (cell_of[i] < 0) {
    list_count[i] = HS_LIST_UNUSABLE;
    return;
  }
  /* the cell hs_cell_index found (cell_of[i]), as coordinates */
  int cx = hs_cell_coord(xi.x, p.grid.origin_x, p.grid.inv_cell_size, p.grid.nx);
  int cy = hs_cell_coord(xi.y, p.grid.origin_y, p.grid.inv_cell_size, p.grid.ny);
  hs_wide_block_runs(cx, cy, p.grid, cell_start, cell_count, begin, end);
  float reach2 = p.list_reach * p.list_reach;
  HS_GLOBAL unsigned int* row = list + (hs_long)i * HS_LIST_WIDTH;
  unsigned int n = 0u;
  for (int k = 0; k < 2 * HS_LIST_BLOCK + 1; ++k) {
    for (unsigned int s = begin[k]; s < end[k]; ++s) {
      unsigned int j = cell_particles[s];
      if ((int)j == i) continue;
      hs_float2 d = position[j] - xi;
      if (!hs_within(d, reach2)) continue;
      if (n == HS_LIST_WIDTH) {
        list_count[i] = HS_LIST_UNUSABLE;
        return;
      }
      row[n++] = j;
    }
  }
  list_count[i] = n;
}

/* Whether a particle at x has moved too far from where its list was built
 * for the lists to serve another step (NaN counts as too far). */
HS_FN int hs_list_outgrown(hs_float2 x, hs_float2 origin, float drift2) {
  hs_float2 d = x - origin;
  return !(d.x * d.x + d.y * d.y <= drift2);
}

/* hs_small_force from particle i's list: the same contacts, in the same
 * order, so the same bits. Its touching entries are kept where the grid
 * path would meet them (a cell of the 3x3 block round i's) and sorted by
 * (cell index, id): the block's rows bottom to top, their cells left to
 * right, each cell in id order. A particle the list cannot serve takes the
 * grid path. */
HS_FN hs_disk_sum hs_small_force_listed(int i, HS_GLOBAL const hs_float2* position, HS_GLOBAL const hs_float2* velocity,
                                        HS_GLOBAL const float* angular_velocity, HS_GLOBAL const int* ids,
                                        HS_GLOBAL const int* cell_of, HS_GLOBAL const unsigned int* cell_start,
                                        HS_GLOBAL const unsigned int* cell_count,
                                        HS_GLOBAL const unsigned int* cell_particles, HS_GLOBAL const hs_wall* walls,
                                        hs_small_params p, HS_GLOBAL const unsigned int* list,
                                        HS_GLOBAL const unsigned int* list_count, HS_GLOBAL const hs_contact* old_table,
                                        HS_GLOBAL hs_contact* new_table) {
  unsigned int n = list_count[i];
  int cell = cell_of[i];
  if (n > HS_LIST_WIDTH || cell < 0)
    return hs_small_force(i, position, velocity, angular_velocity, ids, cell_of, cell_start, cell_count,
                          cell_particles, walls, p, old_table, new_table);
  hs_float2 xi = position[i];
  hs_float2 vi = velocity[i];
  float wi = angular_velocity[i];
  float reach = p.radius + p.radius;
  int cx = hs_cell_coord(xi.x, p.grid.origin_x, p.grid.inv_cell_size, p.grid.nx);
  int cy = hs_cell_coord(xi.y, p.grid.origin_y, p.grid.inv_cell_size, p.grid.ny);
  int order_cell[HS_LIST_WIDTH], order_id[HS_LIST_WIDTH];
  unsigned int order_slot[HS_LIST_WIDTH];
  int m = 0;
  HS_GLOBAL const unsigned int* row = list + (hs_long)i * HS_LIST_WIDTH;
  for (unsigned int e = 0u; e < n; ++e) {
    unsigned int j = row[e];
    hs_float2 xj = position[j];
    if (!hs_touching(xj - xi, reach)) continue;
    /* j's cell as hs_cell_index finds it (cell_of[j]), without a division */
    int jx = hs_cell_coord(xj.x, p.grid.origin_x, p.grid.inv_cell_size, p.grid.nx);
    int jy = hs_cell_coord(xj.y, p.grid.origin_y, p.grid.inv_cell_size, p.grid.ny);
    if (jx < 0 || jy < 0 || jx - cx < -1 || jx - cx > 1 || jy - cy < -1 || jy - cy > 1) continue;
    int cj = jy * p.grid.nx + jx;
    int id = ids[j];
    int t = m;
    for (; t > 0 && (order_cell[t - 1] > cj || (order_cell[t - 1] == cj && order_id[t - 1] > id)); --t) {
      order_cell[t] = order_cell[t - 1];
      order_id[t] = order_id[t - 1];
      order_slot[t] = order_slot[t - 1];
    }
    order_cell[t] = cj;
    order_id[t] = id;
    order_slot[t] = j;
    ++m;
  }
  hs_disk_sum sum = hs_disk_sum_begin(old_table, new_table, i, HS_SMALL_CONTACTS);
  for (int t = 0; t < m; ++t) {
    unsigned int j = order_slot[t];
    hs_add_disk_contact(&sum, order_id[t], position[j] - xi, velocity[j] - vi, p.radius, p.radius, wi,
                        angular_velocity[j], p.damping_pair, p.law);
  }
  hs_add_small_wall_contacts(&sum, walls, p, xi, vi, wi);
  hs_rows_end(&sum.rows);
  return sum;
}

#endif /* HS_CL_NEIGHBOURS_H */
