/* The uniform grid (hs_grid): the cell of a point, and the cells under a
 * range. */
#ifndef HS_CL_GRID_H
#define HS_CL_GRID_H

#include "cl/platform.h"
#include "cl/types.h"

/* Cell coordinate along one axis, or -1 outside the grid (and for NaN):
 * particles outside the domain are reported, never clamped into a border.
 * f >= 0 here, where truncation is the floor (and needs no libm call). */
HS_FN int hs_cell_coord(float x, float origin, float inv_cell_size, int n) {
  float f = (x - origin) * inv_cell_size;
  if (!(f >= 0.0f && f < (float)n)) return -1;
  int c = (int)f;
  return c < n ? c : -1;
}

/* Linear cell index (row-major, y major), or -1 outside the grid. */
HS_FN int hs_cell_index(hs_grid g, hs_float2 p) {
  int cx = hs_cell_coord(p.x, g.origin_x, g.inv_cell_size, g.nx);
  int cy = hs_cell_coord(p.y, g.origin_y, g.inv_cell_size, g.ny);
  return (cx < 0 || cy < 0) ? -1 : cy * g.nx + cx;
}

/* First and last cell along one axis under [lo, hi], clipped to the grid.
 * Clamped in float first (NaN counts as below), so a far-away particle
 * cannot overflow the int conversion. */
HS_FN void hs_cell_span(float lo, float hi, float origin, float inv_cell, int cells, int* first, int* last) {
  float a = hs_floor((lo - origin) * inv_cell);
  float b = hs_floor((hi - origin) * inv_cell);
  a = a > -1.0f ? a : -1.0f;
  a = a < (float)cells ? a : (float)cells;
  b = b > -1.0f ? b : -1.0f;
  b = b < (float)cells ? b : (float)cells;
  *first = (int)a < 0 ? 0 : (int)a;
  *last = (int)b > cells - 1 ? cells - 1 : (int)b;
}

/* The slots of the particles in cells x0..x1 of the row that starts at cell
 * `row`: one contiguous run of cell_particles, [*begin, *end). */
HS_FN void hs_row_run(int row, int x0, int x1, HS_GLOBAL const unsigned int* cell_start,
                      HS_GLOBAL const unsigned int* cell_count, unsigned int* begin, unsigned int* end) {
  *begin = cell_start[row + x0];
  *end = cell_start[row + x1] + cell_count[row + x1];
}

/* The slots of the particles in the 3x3 block of cells around `cell`, as
 * one run per row: the three cells of a row are consecutive in the cell
 * order, so their particles form one contiguous run of cell_particles. Run k
 * is [begin[k], end[k]); a row outside the grid, or a particle outside it
 * (cell < 0), gives empty runs. Visiting the runs in order visits the rows
 * bottom to top and, within a cell, the stored order. */
HS_FN void hs_block_runs(int cell, hs_grid g, HS_GLOBAL const unsigned int* cell_start,
                         HS_GLOBAL const unsigned int* cell_count, unsigned int* begin, unsigned int* end) {
  for (int k = 0; k < 3; ++k) begin[k] = end[k] = 0u;
  if (cell < 0) return;
  int cx = cell % g.nx;
  int cy = cell / g.nx;
  int x0 = cx > 0 ? cx - 1 : 0;
  int x1 = cx + 1 < g.nx ? cx + 1 : g.nx - 1;
  for (int k = 0; k < 3; ++k) {
    int y = cy - 1 + k;
    if (y < 0 || y >= g.ny) continue;
    hs_row_run(y * g.nx, x0, x1, cell_start, cell_count, &begin[k], &end[k]);
  }
}

#endif /* HS_CL_GRID_H */
