#include "scheduler/small_parallel.h"

#include "scheduler/lane_contacts.h"
#include "scheduler/lane_tests.h"
#include "scheduler/parallel.h"
#include "scheduler/prefetch.h"
#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>
#include <limits>

#include "cl/grid.h"
#include "cl/neighbours.h"
#include "host/reference.h"
#include "scheduler/step_common.h"

namespace hetsim {
namespace {
constexpr std::size_t kGrain = 256;  // an owned chunk's particles, at least (where the range has them)

// A version no grid had before (CellGrid::version): one counter for every
// grid, so that a grid rebuilt in another's memory is never taken for it.
std::uint64_t new_grid_version() {
  static std::atomic<std::uint64_t> last{0};
  return last.fetch_add(1, std::memory_order_relaxed) + 1;
}

// The cells of positions p[lo, hi) into cell[lo, hi) (hs_cell_index), and
// their survey. Four at a time on SSE2, with the same float operations and
// tests: NaN and every position outside the grid give -1.
CellSurvey find_cells(const hs_grid& g, const hs_float2* p, int* cell, std::size_t lo, std::size_t hi) {
  CellSurvey survey;
  std::size_t i = lo;
#if defined(__SSE2__)
  // SSE2 has no 32-bit min and max: a compare and a select.
  const auto min4 = [](__m128i a, __m128i b) {
    const __m128i a_above = _mm_cmpgt_epi32(a, b);
    return _mm_or_si128(_mm_and_si128(a_above, b), _mm_andnot_si128(a_above, a));
  };
  const auto max4 = [](__m128i a, __m128i b) {
    const __m128i a_above = _mm_cmpgt_epi32(a, b);
    return _mm_or_si128(_mm_and_si128(a_above, a), _mm_andnot_si128(a_above, b));
  };
  const __m128 origin_x = _mm_set1_ps(g.origin_x), origin_y = _mm_set1_ps(g.origin_y);
  const __m128 inv_cell = _mm_set1_ps(g.inv_cell_size), zero = _mm_setzero_ps();
  const __m128 nx_f = _mm_set1_ps(float(g.nx)), ny_f = _mm_set1_ps(float(g.ny));
  const __m128i nx = _mm_set1_epi32(g.nx), ny = _mm_set1_epi32(g.ny), none = _mm_set1_epi32(-1);
  const __m128i no_lowest = _mm_set1_epi32(std::numeric_limits<int>::max());
  __m128i lowest = no_lowest, highest = none;
  for (; i + 4 <= hi; i += 4) {
    const __m128 a = _mm_loadu_ps(&p[i].x), b = _mm_loadu_ps(&p[i + 2].x);  // x0 y0 x1 y1, x2 y2 x3 y3
    const __m128 fx = _mm_mul_ps(_mm_sub_ps(_mm_shuffle_ps(a, b, _MM_SHUFFLE(2, 0, 2, 0)), origin_x), inv_cell);
    const __m128 fy = _mm_mul_ps(_mm_sub_ps(_mm_shuffle_ps(a, b, _MM_SHUFFLE(3, 1, 3, 1)), origin_y), inv_cell);
    const __m128 in_range = _mm_and_ps(_mm_and_ps(_mm_cmpge_ps(fx, zero), _mm_cmplt_ps(fx, nx_f)),
                                       _mm_and_ps(_mm_cmpge_ps(fy, zero), _mm_cmplt_ps(fy, ny_f)));
    const __m128i cx = _mm_cvttps_epi32(fx), cy = _mm_cvttps_epi32(fy);  // truncation: the floor where in range
    const __m128i valid = _mm_and_si128(_mm_castps_si128(in_range),
                                        _mm_and_si128(_mm_cmplt_epi32(cx, nx), _mm_cmplt_epi32(cy, ny)));
    // cy * nx + cx: SSE2 multiplies two lanes at a time (the low 32 bits are
    // the int product wherever the lane is valid).
    const __m128i even = _mm_mul_epu32(cy, nx), odd = _mm_mul_epu32(_mm_srli_epi64(cy, 32), nx);
    const __m128i product = _mm_unpacklo_epi32(_mm_shuffle_epi32(even, _MM_SHUFFLE(0, 0, 2, 0)),
                                               _mm_shuffle_epi32(odd, _MM_SHUFFLE(0, 0, 2, 0)));
    const __m128i index = _mm_and_si128(valid, _mm_add_epi32(product, cx));
    const __m128i found = _mm_or_si128(index, _mm_andnot_si128(valid, none));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(cell + i), found);
    lowest = min4(lowest, _mm_or_si128(index, _mm_andnot_si128(valid, no_lowest)));
    highest = max4(highest, found);
  }
  alignas(16) int lowest4[4], highest4[4];
  _mm_store_si128(reinterpret_cast<__m128i*>(lowest4), lowest);
  _mm_store_si128(reinterpret_cast<__m128i*>(highest4), highest);
  for (int k = 0; k < 4; ++k) survey = CellSurvey::combine(survey, CellSurvey{lowest4[k], highest4[k]});
#endif
  for (; i != hi; ++i) survey.add(cell[i] = hs_cell_index(g, p[i]));
  return survey;
}

// Appends to known.moved the slots in [lo, hi) whose cell differs from
// `previous` (four compared at a time on SSE2).
void record_moved(const int* cell, const int* previous, std::size_t lo, std::size_t hi, KnownCells& known) {
  const auto append = [&](std::size_t s) { known.moved[known.moved_count.fetch_add(1, std::memory_order_relaxed)] = unsigned(s); };
  std::size_t i = lo;
#if defined(__SSE2__)
  for (; i + 4 <= hi; i += 4) {
    const __m128i same = _mm_cmpeq_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(cell + i)),
                                         _mm_loadu_si128(reinterpret_cast<const __m128i*>(previous + i)));
    if (_mm_movemask_epi8(same) == 0xFFFF) continue;
    for (std::size_t k = i; k != i + 4; ++k)
      if (cell[k] != previous[k]) append(k);
  }
#endif
  for (; i != hi; ++i)
    if (cell[i] != previous[i]) append(i);
}

// Whether some particle in [lo, hi) has moved too far from its origin
// (hs_list_outgrown); four at a time on SSE2, with the same operations.
bool any_outgrown(const hs_float2* x, const hs_float2* origin, float drift2, std::size_t lo, std::size_t hi) {
  std::size_t i = lo;
#if defined(__SSE2__)
  const __m128 limit = _mm_set1_ps(drift2);
  for (; i + 4 <= hi; i += 4) {
    const __m128 da = _mm_sub_ps(_mm_loadu_ps(&x[i].x), _mm_loadu_ps(&origin[i].x));
    const __m128 db = _mm_sub_ps(_mm_loadu_ps(&x[i + 2].x), _mm_loadu_ps(&origin[i + 2].x));
    const __m128 sa = _mm_mul_ps(da, da), sb = _mm_mul_ps(db, db);
    const __m128 d2 = _mm_add_ps(_mm_shuffle_ps(sa, sb, _MM_SHUFFLE(2, 0, 2, 0)), _mm_shuffle_ps(sa, sb, _MM_SHUFFLE(3, 1, 3, 1)));
    if (_mm_movemask_ps(_mm_cmpnle_ps(d2, limit)) != 0) return true;  // not within: NaN included
  }
#endif
  for (; i != hi; ++i)
    if (hs_list_outgrown(x[i], origin[i], drift2)) return true;
  return false;
}
}

CellSurvey survey_cells(const hs_grid& grid, std::span<const hs_float2> position, std::vector<int>& cell_of) {
  cell_of.resize(position.size());
  return parallel::reduce_owned(
      0, position.size(), kGrain, CellSurvey{},
      [&](std::size_t lo, std::size_t hi, CellSurvey seen) {
        return CellSurvey::combine(seen, find_cells(grid, position.data(), cell_of.data(), lo, hi));
      },
      CellSurvey::combine, "grid cells");
}

void build_grid_parallel(const hs_grid& grid, std::span<const hs_float2> position, std::span<const std::int32_t> id,
                         CellGrid& out, const CellSurvey* known) {
  const std::size_t cells = std::size_t(grid.nx) * std::size_t(grid.ny);
  const std::size_t nx = std::size_t(grid.nx);
  out.grid = grid;
  const CellSurvey occupied = known ? *known : survey_cells(grid, position, out.cell_of);
  out.version = new_grid_version();
  out.updated_from = 0;
  out.changed.clear();
  // Only the occupied rows are counted, scanned and sorted. Every other row
  // keeps count 0 and start 0: an empty run wherever it is read, the same as
  // the full prefix sum gives (docs/performance.md, "Row window").
  if (out.cell_count.size() != cells) {
    out.cell_count.assign(cells, 0u);
    out.cell_start.assign(cells, 0u);
    out.window_first = out.window_last = 0;
  }
  const bool any = occupied.lowest <= occupied.highest;
  const std::size_t first = any ? std::size_t(occupied.lowest) / nx * nx : 0;
  const std::size_t last = any ? (std::size_t(occupied.highest) / nx + 1) * nx : 0;
  // Counts restart from zero in the new window; the last window's cells
  // outside it go back to count 0 and start 0 (the scan rewrites every start
  // inside the new window).
  const auto clear = [&](std::vector<unsigned int>& v, std::size_t lo, std::size_t hi) {
    if (lo < hi) std::fill(v.begin() + std::ptrdiff_t(lo), v.begin() + std::ptrdiff_t(hi), 0u);
  };
  clear(out.cell_count, std::min(out.window_first, first), std::max(out.window_last, last));
  clear(out.cell_start, out.window_first, std::min(out.window_last, first));
  clear(out.cell_start, std::max(out.window_first, last), out.window_last);
  out.window_first = first;
  out.window_last = last;
  out.outside_count = 0;
  out.first_outside = -1;
  bool ids_ascending = true;  // then every cell is filled in id order already
  for (std::size_t i = 0; i < position.size(); ++i) {
    const int c = out.cell_of[i];
    if (i > 0 && id[i] < id[i - 1]) ids_ascending = false;
    if (c >= 0) {
      ++out.cell_count[std::size_t(c)];
    } else {
      ++out.outside_count;
      if (out.first_outside < 0 || id[i] < out.first_outside) out.first_outside = id[i];
    }
  }
  // Each cell's end, then the particles placed backwards from it: the start
  // is what remains, with no cursor array to copy.
  unsigned int running = 0;
  for (std::size_t c = first; c < last; ++c) {
    running += out.cell_count[c];
    out.cell_start[c] = running;
  }
  out.cell_particles.resize(running);
  for (std::size_t i = position.size(); i-- > 0;)
    if (out.cell_of[i] >= 0) out.cell_particles[--out.cell_start[std::size_t(out.cell_of[i])]] = unsigned(i);
  // Each cell now holds its slots in ascending order, which is id order
  // unless Z-order sorting moved the particles. Then, insertion sort by id:
  // cells hold a handful of particles, and they are nearly in id order.
  if (ids_ascending) return;
  for (std::size_t c = first; c < last; ++c) {
    const unsigned int n = out.cell_count[c];
    if (n < 2) continue;
    unsigned int* cell = out.cell_particles.data() + out.cell_start[c];
    for (unsigned int s = 1; s < n; ++s) {
      const unsigned int slot = cell[s];
      const std::int32_t key = id[slot];
      unsigned int t = s;
      for (; t > 0 && id[cell[t - 1]] > key; --t) cell[t] = cell[t - 1];
      cell[t] = slot;
    }
  }
}

bool update_grid_parallel(std::span<const std::int32_t> id, std::span<const int> previous,
                          std::span<const unsigned int> moved, const CellSurvey& survey, GridUpdateScratch& scratch,
                          CellGrid& out, std::size_t most_moved) {
  using Edit = GridUpdateScratch::Edit;
  const std::size_t nx = std::size_t(out.grid.nx), n = out.cell_of.size();
  if (moved.size() > most_moved || survey.lowest > survey.highest || previous.size() != n ||
      out.cell_count.size() != nx * std::size_t(out.grid.ny))
    return false;
  const std::size_t first = std::size_t(survey.lowest) / nx * nx, last = (std::size_t(survey.highest) / nx + 1) * nx;
  if (first != out.window_first || last != out.window_last) return false;
  std::vector<Edit>& edits = scratch.edits;
  edits.clear();
  for (const unsigned int s : moved) {
    const int from = previous[s], to = out.cell_of[s];
    if (from < 0 || to < 0) return false;  // outside_count and first_outside would change
    if (from == to) continue;
    edits.push_back({from, id[s], s, false});
    edits.push_back({to, id[s], s, true});
  }
  // By cell; in a cell its leavers, then its arrivals in id order.
  std::sort(edits.begin(), edits.end(), [](const Edit& a, const Edit& b) {
    if (a.cell != b.cell) return a.cell < b.cell;
    if (a.arrives != b.arrives) return b.arrives;
    return a.id < b.id;
  });
  // Groups: each edited cell, with the cells since the last edited one.
  // Between two edited cells the starts shift by the arrivals so far less
  // the leavers so far (`shift`); where that is zero nothing moves, so a
  // group whose shift before it is zero begins a region of its own, and only
  // the regions' slots move. Every group's new places are known from its
  // shift, so the groups run in parallel, reading the regions' old slots
  // from a scratch copy.
  std::vector<GridUpdateScratch::Group>& groups = scratch.groups;
  std::vector<GridUpdateScratch::SlotRange>& regions = scratch.regions;
  groups.clear();
  regions.clear();
  long long shift = 0;
  for (std::size_t e = 0; e != edits.size();) {
    const int cell = edits[e].cell;
    const bool begins_region = shift == 0;
    if (begins_region) regions.push_back({out.cell_start[std::size_t(cell)], 0});
    groups.push_back({cell, begins_region ? cell : groups.back().cell + 1, e, 0, int(shift)});
    for (; e != edits.size() && edits[e].cell == cell; ++e) shift += edits[e].arrives ? 1 : -1;
    groups.back().last_edit = e;
    if (shift == 0) regions.back().end = out.cell_start[std::size_t(cell)] + out.cell_count[std::size_t(cell)];
  }
  if (shift != 0) return false;  // unreachable: every move leaves one cell and arrives in another
  out.updated_from = out.version;
  out.version = new_grid_version();
  out.changed.clear();
  for (const GridUpdateScratch::Group& group : groups)  // the regions' cells
    if (group.shift == 0)
      out.changed.push_back({std::size_t(group.cell), std::size_t(group.cell)});
    else
      out.changed.back().last = std::size_t(group.cell);
  scratch.slots.resize(out.cell_particles.size());
  parallel::for_range(0, regions.size(), 1, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t r = lo; r != hi; ++r)
      std::copy(out.cell_particles.begin() + regions[r].begin, out.cell_particles.begin() + regions[r].end,
                scratch.slots.begin() + regions[r].begin);
  }, "grid update: the regions' slots");
  parallel::for_range(0, groups.size(), 8, [&](std::size_t lo, std::size_t hi) {
    unsigned int* to = out.cell_particles.data();
    const unsigned int* from = scratch.slots.data();
    for (std::size_t g = lo; g != hi; ++g) {
      const GridUpdateScratch::Group& group = groups[g];
      const auto c = std::size_t(group.cell), span = std::size_t(group.span_first);
      const int d = group.shift;
      // The cells since the last edited one keep their slots, shifted.
      if (span < c) {
        const unsigned int begin = out.cell_start[span], end = out.cell_start[c];
        std::copy(from + begin, from + end, to + std::ptrdiff_t(begin) + d);
        for (std::size_t k = span; k != c; ++k) out.cell_start[k] = unsigned(int(out.cell_start[k]) + d);
      }
      // The edited cell: its stayers, in id order, merged with its arrivals.
      const unsigned int start = unsigned(int(out.cell_start[c]) + d);
      unsigned int written = start;
      std::size_t e = group.first_edit;
      while (e != group.last_edit && !edits[e].arrives) ++e;  // its leavers, skipped below by their new cells
      const unsigned int* stayer = from + out.cell_start[c];
      for (const unsigned int* end = stayer + out.cell_count[c]; stayer != end; ++stayer) {
        if (std::size_t(out.cell_of[*stayer]) != c) continue;  // it left
        for (const std::int32_t key = id[*stayer]; e != group.last_edit && edits[e].id < key; ++e)
          to[written++] = edits[e].slot;
        to[written++] = *stayer;
      }
      for (; e != group.last_edit; ++e) to[written++] = edits[e].slot;
      out.cell_start[c] = start;
      out.cell_count[c] = written - start;
    }
  }, "grid update");
  return true;
}

namespace {

// The walls' lines as separate coordinates, four to a vector, for
// hs_wall_force's first test (padding lanes are never tested).
struct WallLines {
  std::vector<float> ax, ay, ex, ey, inv_length2;
  std::size_t count = 0;
  explicit WallLines(std::span<const hs_wall> walls) : count(walls.size()) {
    const std::size_t padded = (walls.size() + kTestLanes - 1) / kTestLanes * kTestLanes;
    for (std::vector<float>* v : {&ax, &ay, &ex, &ey, &inv_length2}) v->assign(padded, 0.0f);
    for (std::size_t w = 0; w != walls.size(); ++w) {
      ax[w] = walls[w].ax;
      ay[w] = walls[w].ay;
      ex[w] = walls[w].bx - walls[w].ax;
      ey[w] = walls[w].by - walls[w].ay;
      inv_length2[w] = walls[w].inv_length2;
    }
  }
};

// Bit k set where wall first + k may touch a disk at p (radius2 = r * r): where
// hs_wall_force's test against the wall's line does not rule it out (the
// same operations, NaN included).
unsigned int walls_maybe_touching(const WallLines& lines, std::size_t first, hs_float2 p, float radius2) {
#if defined(__SSE2__)
  const __m128 cross = _mm_sub_ps(
      _mm_mul_ps(_mm_loadu_ps(lines.ex.data() + first), _mm_sub_ps(_mm_set1_ps(p.y), _mm_loadu_ps(lines.ay.data() + first))),
      _mm_mul_ps(_mm_loadu_ps(lines.ey.data() + first), _mm_sub_ps(_mm_set1_ps(p.x), _mm_loadu_ps(lines.ax.data() + first))));
  const __m128 distance2 = _mm_mul_ps(_mm_mul_ps(cross, cross), _mm_loadu_ps(lines.inv_length2.data() + first));
  return unsigned(_mm_movemask_ps(_mm_cmpnge_ps(distance2, _mm_set1_ps(radius2))));
#else
  unsigned int mask = 0;
  for (std::size_t k = 0; k < kTestLanes; ++k) {
    const float cross = lines.ex[first + k] * (p.y - lines.ay[first + k]) - lines.ey[first + k] * (p.x - lines.ax[first + k]);
    if (!(cross * cross * lines.inv_length2[first + k] >= radius2)) mask |= 1u << k;
  }
  return mask;
#endif
}

// The failure of particle `id`'s contact row: HS_STEP_CONTACTS_FULL where it
// overflowed.
unsigned int row_failure(const hs_disk_sum& sum, std::int32_t id) {
  return sum.rows.overflow ? hs_failure(unsigned(id), HS_STEP_CONTACTS_FULL) : HS_NO_FAILURE;
}

// hs_small_force for the particles of one chunk of the cell-ordered copy
// (small_forces_parallel): for the particle in slot s, whose slot in the
// state is i, the same candidates in the same order, and the same function
// for each pair, writing the same row. Candidates that do not touch are
// skipped, as hs_small_force skips them; a touching one's velocity, spin
// and id come from the state, at its slot in cell_particles. What every
// particle's sum shares is found once a chunk (a quarter of the gather's
// instructions were these, found again for each particle).
class SmallGather {
 public:
  // The rows' lengths: old_length, those of old_table's rows (null where
  // not known), and new_length, those of new_table's rows, which the gather
  // brings up to date in place (null: none kept). new_known: whether
  // new_length held the lengths of the rows before this step wrote them.
  struct RowLengths {
    const std::uint8_t* old_length = nullptr;
    std::uint8_t* new_length = nullptr;
    bool new_known = false;
  };
  SmallGather(const CellOrderedCopy& copy, const SmallState& small, const unsigned int* cell_particles,
              const WallLines& lines, const hs_small_params& p, const hs_contact* old_table, hs_contact* new_table,
              RowLengths lengths)
      : x_(copy.x.data()), y_(copy.y.data()), cell_(copy.cell.data()), row_runs_(copy.row_runs.data()),
        walls_near_(copy.walls_near.data()), nx_(p.grid.nx),
        runs_origin_(copy.runs_origin(p.grid.nx)), marks_origin_(copy.marks_origin(p.grid.nx)),
        cell_particles_(cell_particles),
        velocity_(small.velocity.data()), angular_velocity_(small.angular_velocity.data()), id_(small.id.data()),
        walls_(copy.walls), lines_(lines), p_(p), old_table_(old_table), new_table_(new_table),
        lengths_(lengths), reach2_((p.radius + p.radius) * (p.radius + p.radius)),
        springs_(p.radius, p.damping_pair, p.law) {
    // Lanes past a batch's contacts keep an earlier contact's inputs,
    // computed and never summed; at first, a pair a reach apart at rest.
    for (unsigned int k = 0; k != kContactLanes; ++k) {
      batch_.dx[k] = p.radius + p.radius;
      batch_.dy[k] = batch_.vx[k] = batch_.vy[k] = batch_.omega_j[k] = batch_.shear[k] = batch_.roll[k] = 0.0f;
    }
  }

  // Slots [lo, hi) into out; returns the first failure (the lowest id's).
  // Two ways with the same sums. Where more than a quarter of the chunk's
  // first rows were empty (grains in flight), the particles that touch
  // nothing are found first and the sums of the others called
  // (run_skipping); else (a settled bed) each sum is inlined in the loop
  // (run_loop). Inlined, the sum takes the registers of the short test (10 %
  // more instructions in the peer's 1M bed); called, it costs a call a
  // particle where nearly every particle needs one (4 % in the settled wave
  // machine).
  unsigned int run(std::size_t lo, std::size_t hi, Loads& out) {
    const std::uint8_t* old_length = lengths_.old_length;
    const std::size_t first_end = std::min(hi, lo + kRowPrefetch);
    std::size_t empty = 0;
    for (std::size_t s = lo; s != first_end; ++s) {
      const unsigned int i = cell_particles_[s];
      prefetch_rows(i, old_length);
      if (old_length) empty += old_length[i] == 0;
    }
    // A particle is skipped only where both tables' lengths are known.
    const bool may_skip = old_length && lengths_.new_known;
    return may_skip && 4 * empty > first_end - lo ? run_skipping(lo, hi, out) : run_loop(lo, hi, out);
  }

 private:
  // Slots in cell order visit the contact tables' rows (kept in slot
  // order) out of order, and a row's first load would wait on the cache:
  // the row kRowPrefetch slots ahead is asked for early (a hint: no result
  // changes).
  // Where the lengths say a row held nothing, neither row is asked for:
  // its particle most likely touches nothing again.
  static constexpr std::size_t kRowPrefetch = 32;
  void prefetch_rows(unsigned int i, const std::uint8_t* old_length) const {
    if (old_length && old_length[i] == 0) return;
    const char* old_row = reinterpret_cast<const char*>(old_table_ + std::size_t(i) * HS_SMALL_CONTACTS);
    const char* new_row = reinterpret_cast<const char*>(new_table_ + std::size_t(i) * HS_SMALL_CONTACTS);
    constexpr std::size_t kCacheLine = 64;
    prefetch_line(old_row);
    prefetch_line(old_row + kCacheLine);
    prefetch_line(new_row);
    prefetch_line(new_row + kCacheLine);
  }

  // Where more than a quarter of the chunk's first rows were empty: the
  // chunk in blocks of kBlock slots. Each block's particles that touch
  // nothing are first given the empty sum, and the others listed
  // (find_pending); then each listed particle's sum is called. The first
  // pass calls nothing, so GCC keeps its pointers and vectors in registers,
  // where one loop with the calls in it spilled and reloaded them for each
  // particle (docs/performance.md, "The pass that calls nothing"). Each sum
  // is its particle's own, so their order changes no bit.
  static constexpr std::size_t kBlock = 64;
  static constexpr unsigned int kWallsNear = 1u << 31;  // a listed slot's flag (slots are ints: below 2^31)
  __attribute__((noinline)) unsigned int run_skipping(std::size_t lo, std::size_t hi, Loads& out) {
    unsigned int pending[kBlock];
    unsigned int seen = HS_NO_FAILURE;
    for (std::size_t first = lo; first < hi; first += kBlock) {
      const std::size_t count = find_pending(first, std::min(hi, first + kBlock), pending, out);
      for (std::size_t k = 0; k != count; ++k) {
        const unsigned int s = pending[k] & ~kWallsNear;
        const unsigned int i = cell_particles_[s];
        const CellOrderedCopy::SlotRange* runs = row_runs_ + (cell_[s] - runs_origin_);
        seen = std::min(seen, (pending[k] & kWallsNear) != 0 ? sum_called<true>(s, i, runs, out)
                                                             : sum_called<false>(s, i, runs, out));
      }
    }
    return seen;
  }

  // The particles of slots [lo, hi) with no wall near, whose rows held
  // nothing and hold nothing (both lengths are known, as run() asks), and
  // which no candidate touches, get the empty sum (hs_disk_sum_begin's
  // zeros), with no row read or written: most of a falling bed's. The
  // others go to `pending` (with kWallsNear where their cell is near a
  // wall), their rows asked for; returns how many.
  std::size_t find_pending(std::size_t lo, std::size_t hi, unsigned int* pending, Loads& out) const {
    const unsigned int* cell_particles = cell_particles_;
    const int* cell = cell_;
    const CellOrderedCopy::SlotRange* row_runs = row_runs_;
    const std::uint8_t* walls_near = walls_near_;
    // A cell's mark is at c - marks_origin, its first run nx before
    // (CellOrderedCopy::runs_origin): one register fewer.
    const std::ptrdiff_t nx = nx_, marks_origin = marks_origin_;
    const std::uint8_t* old_length = lengths_.old_length;
    const std::uint8_t* new_length = lengths_.new_length;
    const float reach2 = reach2_;
    hs_float2* force = out.force.data();
    float* torque = out.torque.data();
    std::size_t count = 0;
    for (std::size_t s = lo; s != hi; ++s) {
      const unsigned int i = cell_particles[s];
      const std::ptrdiff_t mark = cell[s] - marks_origin;
      const bool wall = walls_near[mark] != 0;
      if (!wall && (old_length[i] | new_length[i]) == 0 &&
          !may_touch(x_, y_, reach2, s, row_runs + (mark - nx), nx)) {
        force[i] = hs_float2{0.0f, 0.0f};
        torque[i] = 0.0f;
        continue;
      }
      prefetch_rows(i, old_length);
      pending[count++] = unsigned(s) | (wall ? kWallsNear : 0u);
    }
    return count;
  }

  // Elsewhere (a settled bed, where nearly every particle needs its sum):
  // each sum inlined in the loop.
  __attribute__((noinline)) unsigned int run_loop(std::size_t lo, std::size_t hi, Loads& out) {
    // Members in locals: the rows' lengths are bytes, and a byte store may
    // alias any member, which GCC would then load again after each one.
    const unsigned int* cell_particles = cell_particles_;
    const int* cell = cell_;
    const CellOrderedCopy::SlotRange* row_runs = row_runs_;
    const std::uint8_t* walls_near = walls_near_;
    const std::ptrdiff_t runs_origin = runs_origin_, marks_origin = marks_origin_;
    const std::uint8_t* old_length = lengths_.old_length;
    unsigned int seen = HS_NO_FAILURE;
    for (std::size_t s = lo; s != hi; ++s) {
      if (s + kRowPrefetch < hi) prefetch_rows(cell_particles[s + kRowPrefetch], old_length);
      const unsigned int i = cell_particles[s];
      const std::ptrdiff_t c = cell[s];
      const CellOrderedCopy::SlotRange* runs = row_runs + (c - runs_origin);
      if (walls_near[c - marks_origin] != 0) {
        seen = std::min(seen, sum_called<true>(unsigned(s), i, runs, out));
        continue;
      }
      seen = std::min(seen, sum_of<false>(unsigned(s), i, runs, out));
    }
    return seen;
  }

  // hs_rows_end, except where the new row's marker is known to be in its
  // place already (the row had this length before), with the length kept.
  // A length is written only where it changed: the two threads' particles
  // share the lengths' cache lines.
  void end_rows(hs_contact_rows& rows, unsigned int i) const {
    if (lengths_.new_known && lengths_.new_length[i] == rows.count) return;
    hs_rows_end(&rows);
    if (lengths_.new_length) lengths_.new_length[i] = std::uint8_t(rows.count);
  }

  // The touching candidates of a run of n <= kTestLanes slots from b: bit k
  // for slot b + k.
  __attribute__((always_inline)) static unsigned int touching_in_short_run(const float* x, const float* y,
                                                                          const LaneProbe& probe, unsigned int b,
                                                                          unsigned int n) {
    return lanes_touching(x + b, y + b, probe) & lowest_lanes(n);
  }

  // Whether a candidate in the three rows' runs of slot s may touch: true
  // where one does, or where a run is longer than one test (the full
  // search then finds out). It reads the runs as sum_of does; one function
  // for both cost 5M instructions a step at 1M in what GCC made of it
  // (docs/performance.md, stop 33).
  // (reach2 from the caller's local: a float store of the caller's may
  // alias reach2_, which GCC would then load again.)
  __attribute__((always_inline)) static bool may_touch(const float* x, const float* y, float reach2, std::size_t s,
                                                       const CellOrderedCopy::SlotRange* runs, std::ptrdiff_t nx) {
    const unsigned int b0 = runs[0].begin, n0 = runs[0].end - b0;
    const unsigned int b1 = runs[nx].begin, n1 = runs[nx].end - b1;
    const unsigned int b2 = runs[2 * nx].begin, n2 = runs[2 * nx].end - b2;
    if (std::max(n0, std::max(n1, n2)) > kTestLanes) return true;
    const LaneProbe probe(hs_float2{x[s], y[s]}, reach2);
    return (touching_in_short_run(x, y, probe, b0, n0) | touching_in_short_run(x, y, probe, b1, n1) |
            touching_in_short_run(x, y, probe, b2, n2)) != 0;
  }

  // kWalls: whether the walls are tested; the caller passes false only
  // where the copy says no wall's line passes within reach of the
  // particle's cell (CellOrderedCopy::walls_near), so the sum is the same
  // either way. Without them the compiled loop is shorter by more than the
  // tests it skips (docs/performance.md, "The walls near a cell").
  // Particle i's sum into out (slot s of the copy, runs its cell's three
  // rows' runs, nx apart); returns its row's failure.
  template <bool kWalls>
  __attribute__((noinline)) unsigned int sum_called(unsigned int s, unsigned int i,
                                                    const CellOrderedCopy::SlotRange* runs, Loads& out) {
    return sum_of<kWalls>(s, i, runs, out);
  }
  template <bool kWalls>
  __attribute__((always_inline)) unsigned int sum_of(unsigned int s, unsigned int i,
                                                     const CellOrderedCopy::SlotRange* runs, Loads& out) {
    const float* x = x_;
    const float* y = y_;
    const unsigned int* cell_particles = cell_particles_;
    const hs_small_params& p = p_;
    const std::ptrdiff_t nx = nx_;
    const hs_float2 xi{x[s], y[s]};
    const LaneProbe probe(xi, reach2_);
    // The three rows' runs, from the copy's table (a row outside the grid is
    // an empty run there): that of row y - 1 for cell c = y nx + x, then
    // those of rows y and y + 1 (CellOrderedCopy::runs_origin). Named, not
    // in an array, so that they may stay in registers.
    const unsigned int b0 = runs[0].begin, e0 = runs[0].end;
    const unsigned int b1 = runs[nx].begin, e1 = runs[nx].end;
    const unsigned int b2 = runs[2 * nx].begin, e2 = runs[2 * nx].end;
    const bool short_runs = std::max(e0 - b0, std::max(e1 - b1, e2 - b2)) <= kTestLanes;
    const hs_float2 vi = velocity_[i];
    const float wi = angular_velocity_[i];
    hs_disk_sum sum = hs_disk_sum_begin(old_table_, new_table_, int(i), HS_SMALL_CONTACTS);
    if (lengths_.old_length) sum.rows.old_count = lengths_.old_length[i];
    // Under the spring law the touching pairs are computed four at a time
    // (lane_contacts.h): each is looked up in last step's row as it is met,
    // and the batch's loads are summed and recorded in that order, as
    // hs_add_disk_contact would one by one.
    std::int32_t keys[kContactLanes];
    unsigned int batched = 0;
    // Inlined: called from two places, the batch would otherwise take the
    // sum through memory (2 % of the step's instructions). GCC 12 then
    // warns that loads_, which springs_.loads writes in full, may be read
    // uninitialized: a false positive, silenced here alone.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
    const auto add_batch = [&]() __attribute__((always_inline)) {
      springs_.loads(batch_, wi, loads_);
      for (unsigned int k = 0; k != batched; ++k) {
        hs_history_record(&sum.rows, hs_contact{keys[k], loads_.shear[k], loads_.roll[k]});
        sum.torque += p.radius * loads_.tangential[k] + loads_.rolling[k];
        sum.force += hs_float2{loads_.fx[k], loads_.fy[k]};
      }
      batched = 0;
    };
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
    // Slot j touches (the lane tests are hs_touching's).
    const auto add_pair = [&](unsigned int j) __attribute__((always_inline)) {
      const hs_float2 d = hs_float2{x[j], y[j]} - xi;
      const unsigned int slot = cell_particles[j];
      const std::int32_t key = id_[slot];
      const hs_float2 v = velocity_[slot] - vi;
      if (!p.law.spring) {
        hs_add_disk_contact(&sum, key, d, v, p.radius, p.radius, wi, angular_velocity_[slot], p.damping_pair,
                            p.law);
        return;
      }
      const hs_contact history = hs_history_of(&sum.rows, key);
      keys[batched] = key;
      batch_.dx[batched] = d.x;
      batch_.dy[batched] = d.y;
      batch_.vx[batched] = v.x;
      batch_.vy[batched] = v.y;
      batch_.omega_j[batched] = angular_velocity_[slot];
      batch_.shear[batched] = history.shear;
      batch_.roll[batched] = history.roll;
      if (++batched == kContactLanes) add_batch();
    };
    // The touching candidates, in row order.
    if (short_runs) {
      // The three rows' lanes in one mask: bit r kTestLanes + k for slot
      // k of row r's run.
      const unsigned int touching = touching_in_short_run(x, y, probe, b0, e0 - b0) |
                                    touching_in_short_run(x, y, probe, b1, e1 - b1) << kTestLanes |
                                    touching_in_short_run(x, y, probe, b2, e2 - b2) << (2 * kTestLanes);
      // Lane bit of the mask is slot offset[bit / kTestLanes] + bit (modulo
      // 2^32).
      const unsigned int offset[3] = {b0, b1 - kTestLanes, b2 - 2 * kTestLanes};
      for (unsigned int lanes = touching; lanes != 0; lanes &= lanes - 1) {
        const unsigned int bit = unsigned(std::countr_zero(lanes));
        add_pair(offset[bit / kTestLanes] + bit);
      }
    } else {
      for (std::ptrdiff_t r = 0; r < 3; ++r) {
        const unsigned int end = runs[r * nx].end;
        for (unsigned int first = runs[r * nx].begin; first < end; first += kTestLanes)
          for (unsigned int lanes = lanes_touching(x + first, y + first, probe) & lanes_below(end, first);
               lanes != 0; lanes &= lanes - 1)
            add_pair(first + unsigned(std::countr_zero(lanes)));
      }
    }
    if (batched != 0) add_batch();
    if constexpr (kWalls) {
      const float radius2 = p.radius * p.radius;
      for (std::size_t first = 0; first < lines_.count; first += kTestLanes) {
        for (unsigned int lanes = walls_maybe_touching(lines_, first, xi, radius2) & lanes_below(lines_.count, first);
             lanes != 0; lanes &= lanes - 1) {
          const std::size_t w = first + std::size_t(std::countr_zero(lanes));
          hs_add_wall_contact(&sum, int(w), walls_[w], xi, vi, p.radius, wi, p.damping_wall, p.law);
        }
      }
    }
    end_rows(sum.rows, i);
    out.force[i] = sum.force;
    out.torque[i] = sum.torque;
    return row_failure(sum, id_[i]);
  }

 private:
  const float* x_;
  const float* y_;
  const int* cell_;
  const CellOrderedCopy::SlotRange* row_runs_;
  const std::uint8_t* walls_near_;
  std::ptrdiff_t nx_, runs_origin_, marks_origin_;  // CellOrderedCopy::runs_origin and marks_origin
  const unsigned int* cell_particles_;
  const hs_float2* velocity_;
  const float* angular_velocity_;
  const std::int32_t* id_;
  std::span<const hs_wall> walls_;
  const WallLines& lines_;
  const hs_small_params& p_;
  const hs_contact* old_table_;
  hs_contact* new_table_;
  RowLengths lengths_;
  float reach2_;
  EqualDiskSprings springs_;
  ContactBatch batch_;
  ContactBatchLoads loads_;
};

// The bodies' contacts, after the small-small ones. Runs are disjoint: each
// particle's body contacts are added by one task.
unsigned int body_forces_parallel(const SmallState& small, std::vector<hs_contact>& next_contacts,
                                  const CellGrid& grid, const BodyContacts& bodies, const hs_small_params& params,
                                  Loads& out) {
  return parallel::reduce(
      0, bodies.runs.size(), 1, HS_NO_FAILURE,
      [&](std::size_t lo, std::size_t hi, unsigned int seen) {
        for (std::size_t r = lo; r != hi; ++r)
          seen = std::min(seen, add_body_forces_in_run(small, next_contacts, grid, bodies, params, bodies.runs[r], out));
        return seen;
      },
      [](unsigned int a, unsigned int b) { return std::min(a, b); }, "small-body collision");
}

// Marks the cells of grid row y (row: its nx flags) where a disk of
// `radius` may find wall w's line within reach, as hs_add_wall_contact's
// first test sees it: the columns where the row's band meets the strip of
// half-width radius around the line. In double, with the band and the
// strip each a cell wider (a particle's cell comes from a rounded float
// division) and a slack for the float test's own rounding, so that no cell
// whose particles the test could pass is left unmarked.
void mark_wall_cells(const hs_wall& w, const hs_grid& g, std::ptrdiff_t y, float radius, std::uint8_t* row) {
  const int nx = g.nx;
  const double cell = 1.0 / double(g.inv_cell_size);
  const double ax = w.ax, ay = w.ay, ex = double(w.bx) - ax, ey = double(w.by) - ay;
  const double length = std::sqrt(ex * ex + ey * ey);
  const double scale = std::abs(ax) + std::abs(ay) + length + std::abs(double(g.origin_x)) +
                       std::abs(double(g.origin_y)) + cell * (double(nx) + double(g.ny));
  const double margin = cell + 1e-5 * scale;
  const double strip = (double(radius) + margin) * length;  // |cross| below it: within reach
  const double band_lo = double(g.origin_y) + double(y) * cell - margin, band_hi = band_lo + cell + 2.0 * margin;
  const auto mark = [&](int x0, int x1) { std::fill(row + x0, row + x1 + 1, std::uint8_t(1)); };
  if (!std::isfinite(w.inv_length2) || !(length > 0.0) || !std::isfinite(strip)) return mark(0, nx - 1);
  if (ey == 0.0) {  // parallel to the rows: all of the row or none of it
    const double nearest = ay < band_lo ? band_lo - ay : ay > band_hi ? ay - band_hi : 0.0;
    if (std::abs(ex) * nearest < strip) mark(0, nx - 1);
    return;
  }
  // Where the strip crosses the band's two edges: x - ax = (ex (y - ay) -+ strip) / ey.
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo;
  for (const double band_y : {band_lo, band_hi})
    for (const double side : {-strip, strip}) {
      const double x = ax + (ex * (band_y - ay) + side) / ey;
      x_lo = std::min(x_lo, x);
      x_hi = std::max(x_hi, x);
    }
  const double c_lo = std::floor((x_lo - margin - double(g.origin_x)) / cell);
  const double c_hi = std::floor((x_hi + margin - double(g.origin_x)) / cell);
  if (!(c_lo <= c_hi)) return mark(0, nx - 1);  // NaN: leave nothing to chance
  if (c_hi < 0.0 || c_lo > double(nx - 1)) return;
  mark(int(std::max(c_lo, 0.0)), int(std::min(c_hi, double(nx - 1))));
}

// The copy's table of row runs (CellOrderedCopy::row_runs): each cell's
// three-cell run in its row, over the rows a particle in the grid can
// search. Computed once a cell, where the gather would find the run
// particle by particle from six loads of cell_start and cell_count and the
// clips at the grid's edges (40 % of its time; docs/performance.md, "The
// row runs").
// With them, whether a wall may reach each cell (mark_wall_cells).
void fill_row_runs(const CellGrid& grid, std::span<const hs_wall> walls, float radius, CellOrderedCopy& copy) {
  const std::size_t nx = std::size_t(grid.grid.nx), ny = std::size_t(grid.grid.ny);
  // The rows that hold particles: the build's window, or every row where the
  // grid came without one (the reference build).
  std::size_t first_row = 0, last_row = 0;
  if (grid.window_first < grid.window_last) {
    first_row = grid.window_first / nx;
    last_row = grid.window_last / nx;
  } else if (!grid.cell_particles.empty()) {
    last_row = ny;
  }
  // One row more each side: rows -1 and ny, outside the grid, stay empty.
  const int first_run_row = int(first_row) - 1;
  const std::size_t rows = last_row - first_row + 2;
  // Where the grid is an update of the one the runs are of, over the same
  // rows, only the runs that read a changed cell are found again.
  const bool update = grid.updated_from != 0 && copy.runs_version == grid.updated_from &&
                      copy.first_run_row == first_run_row && copy.row_runs.size() == rows * nx;
  copy.first_run_row = first_run_row;
  copy.row_runs.resize(rows * nx);
  copy.walls_near.resize(rows * nx);
  copy.walls.assign(walls.begin(), walls.end());
  copy.radius = radius;
  copy.runs_version = grid.version;
  const auto run_at = [&](std::size_t y, std::size_t x) {
    CellOrderedCopy::SlotRange& out = copy.row_runs[(y - first_row + 1) * nx + x];
    hs_row_run(int(y * nx), x > 0 ? int(x) - 1 : 0, int(std::min(x + 1, nx - 1)), grid.cell_start.data(),
               grid.cell_count.data(), &out.begin, &out.end);
  };
  parallel::for_range(0, rows, 16, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t k = lo; k != hi; ++k) {
      CellOrderedCopy::SlotRange* out = copy.row_runs.data() + k * nx;
      std::uint8_t* near = copy.walls_near.data() + k * nx;
      std::fill(near, near + nx, std::uint8_t(0));
      const std::ptrdiff_t y = std::ptrdiff_t(first_row + k) - 1;
      if (y < 0 || y >= std::ptrdiff_t(ny)) {
        std::fill(out, out + nx, CellOrderedCopy::SlotRange{0, 0});
        continue;
      }
      for (const hs_wall& w : walls) mark_wall_cells(w, grid.grid, y, radius, near);
      if (update) continue;
      // The edge columns clipped, the others without a test.
      run_at(std::size_t(y), 0);
      if (nx > 1) run_at(std::size_t(y), nx - 1);
      const int row = int(y) * int(nx);
      for (int x = 1; x + 1 < int(nx); ++x)
        hs_row_run(row, x - 1, x + 1, grid.cell_start.data(), grid.cell_count.data(), &out[x].begin, &out[x].end);
    }
  }, "row runs");
  if (!update) return;
  // A run reads its cell and the cells beside it in the row: the changed
  // ranges a cell wider each way, joined where they meet, so that no two
  // tasks write one run.
  std::vector<CellGrid::CellRange>& widened = copy.runs_to_refill;
  widened.clear();
  for (const CellGrid::CellRange& r : grid.changed) {
    const std::size_t first = r.first > 0 ? r.first - 1 : 0, last = std::min(r.last + 1, ny * nx - 1);
    if (!widened.empty() && first <= widened.back().last + 1) widened.back().last = std::max(widened.back().last, last);
    else widened.push_back({first, last});
  }
  parallel::for_range(0, widened.size(), 1, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t r = lo; r != hi; ++r)
      for (std::size_t c = widened[r].first; c <= widened[r].last; ++c) run_at(c / nx, c % nx);
  }, "row runs of the changed cells");
}

}  // namespace

void fill_cell_ordered_copy(const SmallState& small, const CellGrid& grid, std::span<const hs_wall> walls,
                            float radius, CellOrderedCopy& copy) {
  const std::size_t n = grid.cell_particles.size();
  for (std::vector<float>* v : {&copy.x, &copy.y}) {
    v->resize(n + kTestLanes);
    std::fill(v->begin() + std::ptrdiff_t(n), v->end(), 0.0f);  // padding for the last vector load
  }
  copy.cell.resize(n);
  fill_row_runs(grid, walls, radius, copy);
  // The chunk's loop is compiled on its own (noinline), as in the gather below.
  parallel::for_owned(0, n, kGrain, [&](std::size_t lo, std::size_t hi) __attribute__((noinline)) {
    for (std::size_t s = lo; s != hi; ++s) {
      const unsigned int i = grid.cell_particles[s];
      copy.x[s] = small.position[i].x;
      copy.y[s] = small.position[i].y;
      copy.cell[s] = grid.cell_of[i];
    }
  }, "cell-ordered copy");
}

unsigned int small_forces_parallel(const SmallState& small, std::vector<hs_contact>& next_contacts,
                                   const CellGrid& grid, const BodyContacts& bodies, const hs_small_params& params,
                                   const CellOrderedCopy& copy, Loads& out, ContactRowLengths* lengths) {
  static_assert(HS_SMALL_CONTACTS <= 255, "a row's length must fit ContactRowLengths' bytes");
  const std::size_t n = small.position.size();
  out.resize(n);
  SmallGather::RowLengths row_lengths;
  if (lengths) {
    if (lengths->current.size() != n || lengths->next.size() != n) {
      lengths->forget();
      lengths->current.resize(n);
      lengths->next.resize(n);
    }
    if (lengths->current_known) row_lengths.old_length = lengths->current.data();
    row_lengths.new_length = lengths->next.data();
    row_lengths.new_known = lengths->next_known;
    lengths->next_known = false;  // until every row's length is in
  }
  // Slot by slot in cell order: a particle's candidates are contiguous in
  // the copy, and its cell is the one the build found from the same position.
  // The walls are the copy's: those its cells were marked for.
  const std::span<const hs_wall> walls = copy.walls;
  const WallLines lines(walls);
  if (copy.radius != params.radius)
    throw std::logic_error("small_forces_parallel: the cell-ordered copy was marked for disks of another radius");
  const auto min = [](unsigned int a, unsigned int b) { return std::min(a, b); };
  // The chunk's loop is compiled apart from the owned chunks' scheduling
  // (noinline): inlined into it, the phase was 2 % slower on one thread.
  unsigned int failure = parallel::reduce_owned(
      0, grid.cell_particles.size(), kGrain, HS_NO_FAILURE,
      [&](std::size_t lo, std::size_t hi, unsigned int seen) __attribute__((noinline)) {
        SmallGather gather(copy, small, grid.cell_particles.data(), lines, params, small.contacts.data(),
                           next_contacts.data(), row_lengths);
        return std::min(seen, gather.run(lo, hi, out));
      },
      min, "small-small collision");
  // Particles outside the grid meet only the walls (a blow-up on its way to
  // be reported; rare, so serial).
  if (grid.outside_count > 0)
    for (std::size_t i = 0; i != small.position.size(); ++i)
      if (grid.cell_of[i] < 0) {
        const hs_disk_sum sum = hs_small_force(
            int(i), small.position.data(), small.velocity.data(), small.angular_velocity.data(), small.id.data(),
            grid.cell_of.data(), grid.cell_start.data(), grid.cell_count.data(), grid.cell_particles.data(),
            walls.data(), params, small.contacts.data(), next_contacts.data());
        out.force[i] = sum.force;
        out.torque[i] = sum.torque;
        failure = std::min(failure, row_failure(sum, small.id[i]));
        if (lengths) lengths->next[i] = std::uint8_t(sum.rows.count);
      }
  failure = std::min(failure, body_forces_parallel(small, next_contacts, grid, bodies, params, out));
  if (lengths) {
    // The bodies' contacts continued the rows of the particles under them.
    for (const hs_cell_run& run : bodies.runs) {
      const SlotSpan slots = slots_of_run(grid, run);
      for (unsigned int s = slots.begin; s != slots.end; ++s) {
        const unsigned int j = grid.cell_particles[s];
        lengths->next[j] = std::uint8_t(
            hs_rows_resume(small.contacts.data(), next_contacts.data(), int(j), HS_SMALL_CONTACTS).count);
      }
    }
    lengths->next_known = true;
  }
  return failure;
}

void build_small_lists_parallel(const SmallState& small, const CellGrid& grid, const hs_small_params& params,
                                SmallLists& lists) {
  const std::size_t n = small.position.size();
  lists.entries.resize(n * HS_LIST_WIDTH);
  lists.count.resize(n);
  lists.origin.resize(n);
  parallel::for_owned(0, n, kGrain, [&](std::size_t lo, std::size_t hi) {
    for (std::size_t i = lo; i != hi; ++i)
      hs_build_small_list(int(i), small.position.data(), grid.cell_of.data(), grid.cell_start.data(),
                          grid.cell_count.data(), grid.cell_particles.data(), params, lists.entries.data(),
                          lists.count.data(), lists.origin.data());
  }, "neighbour lists");
  ++lists.builds;
}

unsigned int small_forces_listed_parallel(const SmallState& small, std::vector<hs_contact>& next_contacts,
                                          const CellGrid& grid, const SmallLists& lists,
                                          std::span<const hs_wall> walls, const BodyContacts& bodies,
                                          const hs_small_params& params, Loads& out) {
  out.resize(small.position.size());
  const unsigned int failure = parallel::reduce_owned(
      0, small.position.size(), kGrain, HS_NO_FAILURE,
      [&](std::size_t lo, std::size_t hi, unsigned int seen) {
        for (std::size_t i = lo; i != hi; ++i) {
          const hs_disk_sum sum = hs_small_force_listed(
              int(i), small.position.data(), small.velocity.data(), small.angular_velocity.data(), small.id.data(),
              grid.cell_of.data(), grid.cell_start.data(), grid.cell_count.data(), grid.cell_particles.data(),
              walls.data(), params, lists.entries.data(), lists.count.data(), small.contacts.data(),
              next_contacts.data());
          out.force[i] = sum.force;
          out.torque[i] = sum.torque;
          seen = std::min(seen, row_failure(sum, small.id[i]));
        }
        return seen;
      },
      [](unsigned int a, unsigned int b) { return std::min(a, b); }, "small-small collision");
  return std::min(failure, body_forces_parallel(small, next_contacts, grid, bodies, params, out));
}

unsigned int integrate_small_parallel(const SmallState& current, const Loads& load,
                                      const PhysicsParams& physics,
                                      SmallState& next, const hs_grid* grid, KnownCells* next_cells,
                                      ListDrift* drift, bool copy_ids) {
  size_like(current, next);
  if (next_cells) next_cells->cell_of.resize(current.position.size());
  const int* previous_cell = nullptr;
  if (next_cells && next_cells->previous) {
    if (next_cells->previous->size() != current.position.size())
      throw std::logic_error("integrate_small_parallel: the previous cells are not the particles'");
    previous_cell = next_cells->previous->data();
    next_cells->moved.resize(current.position.size());
    next_cells->moved_count = 0;
  }
  if (drift && drift->origin.size() != current.position.size())
    throw std::logic_error("integrate_small_parallel: the lists' origins are not the particles'");
  struct Outcome {
    unsigned int failure = HS_NO_FAILURE;
    CellSurvey cells;
    bool outgrown = false;
  };
  SmallIntegration integration(current, load, nullptr, physics, next);
  if (!copy_ids) integration.next_id = nullptr;
  int* next_cell = next_cells ? next_cells->cell_of.data() : nullptr;
  const hs_grid g = grid ? *grid : hs_grid{};
  const Outcome outcome = parallel::reduce_owned(
      0, current.position.size(), kGrain, Outcome{},
      [&](std::size_t lo, std::size_t hi, Outcome out) {
        out.failure = std::min(out.failure, integration.run(lo, hi));
        // The chunk's cells and drift, from positions still in the cache.
        if (next_cell) out.cells = CellSurvey::combine(out.cells, find_cells(g, integration.next_position, next_cell, lo, hi));
        if (previous_cell) record_moved(next_cell, previous_cell, lo, hi, *next_cells);
        if (drift && !out.outgrown)
          out.outgrown = any_outgrown(integration.next_position, drift->origin.data(), drift->drift2, lo, hi);
        return out;
      },
      [](Outcome a, Outcome b) {
        return Outcome{std::min(a.failure, b.failure), CellSurvey::combine(a.cells, b.cells), a.outgrown || b.outgrown};
      },
      "integrate small");
  if (next_cells) next_cells->survey = outcome.cells;
  if (drift) drift->outgrown = outcome.outgrown;
  return outcome.failure;
}

}  // namespace hetsim
