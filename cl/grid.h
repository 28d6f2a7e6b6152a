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

#endif /* HS_CL_GRID_H */
