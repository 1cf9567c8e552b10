#include "render/footprint.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "render/kernel.h"
#include "render/loops.h"

namespace lf {

void Footprint::reset(int cameras, TileGrid grid) {
  grid_ = grid;
  cameras_ = cameras;
  flags_.assign(static_cast<std::size_t>(cameras) * grid.count(), 0);
}

void Footprint::add(const Footprint& other) {
  if (other.cameras_ != cameras_ || other.grid_.count() != grid_.count() ||
      other.grid_.tile_size() != grid_.tile_size()) {
    throw Error("footprints with different tile grids cannot be merged");
  }
  for (std::size_t i = 0; i < flags_.size(); ++i) flags_[i] |= other.flags_[i];
}

bool Footprint::contains_image(int camera) const {
  const auto first = flags_.begin() + static_cast<std::ptrdiff_t>(index(camera, 0));
  return std::any_of(first, first + grid_.count(), [](std::uint8_t f) { return f != 0; });
}

std::vector<int> Footprint::images() const {
  std::vector<int> out;
  for (int c = 0; c < cameras_; ++c) {
    if (contains_image(c)) out.push_back(c);
  }
  return out;
}

std::vector<TileId> Footprint::tiles() const {
  std::vector<TileId> out;
  for (int c = 0; c < cameras_; ++c) {
    for (int t = 0; t < grid_.count(); ++t) {
      if (contains(c, t)) out.push_back({c, t});
    }
  }
  return out;
}

int Footprint::image_count() const {
  return static_cast<int>(images().size());
}

int Footprint::tile_count() const {
  return static_cast<int>(
      std::count_if(flags_.begin(), flags_.end(), [](std::uint8_t f) { return f != 0; }));
}

namespace {

// The cells of pixel i of `t` (its ray inside the slab) added to `footprint`, unless they equal the
// previous pixel's (`last`): neighbouring pixels nearly always fall in the same cameras and tiles.
// In a refocused plan camera column u1 and row v1 have their own tiles (kernel.h's ChunkTaps).
template <Scheme S>
struct CellAdder {
  const SlabGeometry& g;
  const std::vector<int>& tile_column;
  const std::vector<int>& tile_row;
  Footprint& footprint;
  bool refocused;
  std::array<int, 12> last;

  void add(const detail::ChunkTaps& t, int i) {
    constexpr bool kUvLinear = bilinear_in_uv(S);
    constexpr bool kStLinear = bilinear_in_st(S);
    if (!t.inside[i]) return;
    // A linear axis with one tap has both indices equal (and weight 0); a nearest one has one.
    const int u1 = kUvLinear ? t.u1[i] : t.u0[i], v1 = kUvLinear ? t.v1[i] : t.v0[i];
    const bool own = kUvLinear && refocused;
    const auto column = [&](const int* first, const int* second) {
      return tile_column[static_cast<std::size_t>(kStLinear ? second[i] : first[i])];
    };
    const auto row = [&](const int* first, const int* second) {
      return tile_row[static_cast<std::size_t>(kStLinear ? second[i] : first[i])];
    };
    const int a_column0 = tile_column[static_cast<std::size_t>(t.s0[i])];
    const int a_column1 = column(t.s0, t.s1);
    const int a_row0 = tile_row[static_cast<std::size_t>(t.t0[i])];
    const int a_row1 = row(t.t0, t.t1);
    const std::array<int, 12> cells = {
        t.u0[i],
        u1,
        t.v0[i],
        v1,
        a_column0,
        a_column1,
        own ? tile_column[static_cast<std::size_t>(t.sb0[i])] : a_column0,
        own ? column(t.sb0, t.sb1) : a_column1,
        a_row0,
        a_row1,
        own ? tile_row[static_cast<std::size_t>(t.tb0[i])] : a_row0,
        own ? row(t.tb0, t.tb1) : a_row1};
    if (cells == last) return;
    last = cells;
    for (int b = 0; b < 2; ++b) {
      for (int a = 0; a < 2; ++a) {
        const int camera = cells[2 + b] * g.cameras_u + cells[a];
        for (const int tile_row_first : {cells[8 + 2 * b], cells[9 + 2 * b]}) {
          for (const int tile_col : {cells[4 + 2 * a], cells[5 + 2 * a]})
            footprint.add(camera, tile_row_first + tile_col);
        }
      }
    }
  }
};

// Taps of pixels [begin, end) of a row, chunk by chunk, added.
template <Scheme S>
void add_pixels(const detail::FramePlan& plan, const detail::RowForms& forms,
                detail::ChunkTapsFunction taps, int begin, int end, detail::ChunkTaps& t,
                CellAdder<S>& adder) {
  for (int x0 = begin; x0 < end; x0 += detail::kChunk) {
    const int n = std::min(detail::kChunk, end - x0);
    taps(plan, forms, x0, n, t);
    for (int i = 0; i < n; ++i) adder.add(t, i);
  }
}

struct PixelRange {
  int begin, end;  // [begin, end)
};

// The bands of coordinate values (in coordinate units) in which one axis's contribution to a
// pixel's cells can change: its side of the widened slab (below min, inside, above max), and the
// first and second taps' cells, a cell being `group` indices (1 for cameras, the tile size for
// image pixels). From axis_tap: a linear axis's first tap reaches index j where trunc(c) >=
// 2048 j - 1 and its second where trunc(c) >= 2048 j - 2047; a nearest axis's tap where trunc(c) >=
// 2048 j - 1024. A linear axis's changes come in pairs: on a camera axis the first tap reaching j
// and the second reaching j + 1 (2048 j - 1 and + 1), on an image axis the second and the first
// tap reaching a tile's first index (an index apart). Calls f(from, to) for each band meeting
// [low, high].
template <class F>
void for_each_break(bool linear, int group, double min, double max, double low, double high,
                    F&& f) {
  if (min >= low && min <= high) f(min, min);
  if (max >= low && max <= high) f(max, max);
  // Beyond the slab's edges only the side matters.
  low = std::max(low, min);
  high = std::min(high, max);
  if (!(low <= high)) return;
  const double unit = static_cast<double>(detail::kCoordinateUnit) * group;
  const double from = !linear ? -detail::kWeightOne : group == 1 ? -1.0 : 1.0 - unit / group;
  const double to = !linear ? from : group == 1 ? 1.0 : -1.0;
  for (double j = std::ceil((low - to) / unit); j * unit + from <= high; j += 1) {
    f(j * unit + from, j * unit + to);
  }
}

// The footprint of one row from the geometry: each axis's coordinate c(x) = N(x) / D(x) is
// monotonic along a row whose D is negative throughout, and the float value the taps compute is
// within `error` of it (row_forms's bound). So the pixels whose coordinate is within `error` of a
// value at which the axis's cells can change (for_each_break) lie in a range found by solving
// c(x) = value -+ error; between such ranges no axis's cells change, and one pixel's taps stand for
// all. The ranges' pixels are taken one by one. False (nothing added) for a row whose D nears zero.
template <Scheme S>
bool add_row_by_ranges(const detail::FramePlan& plan, const detail::RowForms& r, int tile_size,
                       detail::ChunkTapsFunction taps, detail::ChunkTaps& t, CellAdder<S>& adder,
                       std::vector<PixelRange>& ranges) {
  constexpr double kEps = 1.0 / (1 << 24);
  const int width = plan.width;
  const double ends[2] = {0.0, static_cast<double>(width - 1)};
  const double db = r.dz_base, ds = r.dz_slope;
  double dz_size = 0, inv_dz_size = 0;
  bool negative = true, positive = true;
  for (const double x : ends) {
    const double dz = db + ds * x, size = std::abs(db) + std::abs(ds * x);
    negative = negative && dz < -1e-3 * size;
    positive = positive && dz > 1e-3 * size;
    dz_size = std::max(dz_size, size);
    inv_dz_size = std::max(inv_dz_size, 1.0 / std::abs(dz));
  }
  if (positive) return true;  // every ray points away from the slab
  // A refocused plan's image coordinates differ per camera: those rows are walked.
  if (!negative || plan.refocused) return false;
  ranges.clear();
  const detail::SlabBounds bounds = detail::slab_bounds(plan);
  const float forms[4][2] = {
      {r.u_base, r.u_slope}, {r.v_base, r.v_slope}, {r.x_base, r.x_slope}, {r.y_base, r.y_slope}};
  const float mins[4] = {bounds.min_u, bounds.min_v, bounds.min_x, bounds.min_y};
  const float maxs[4] = {bounds.max_u, bounds.max_v, bounds.max_x, bounds.max_y};
  for (int a = 0; a < 4; ++a) {
    const double b = forms[a][0], m = forms[a][1];
    double c_end[2], c_size = 0, n_size = 0;
    for (int e = 0; e < 2; ++e) {
      c_end[e] = (b + m * ends[e]) / (db + ds * ends[e]);
      c_size = std::max(c_size, std::abs(c_end[e]));
      n_size = std::max(n_size, std::abs(b) + std::abs(m * ends[e]));
    }
    if (!std::isfinite(c_end[0]) || !std::isfinite(c_end[1])) return false;
    const double error =
        4 * ((3 * kEps * n_size + c_size * 3 * kEps * dz_size) * inv_dz_size + 3 * kEps * c_size) +
        1;
    const bool linear = a < 2 ? bilinear_in_uv(S) : bilinear_in_st(S);
    const int group = a < 2 ? 1 : tile_size;
    // Where c(x) = k: the end nearer k when the row does not reach it, else the solution (NaN for
    // a c too flat to solve for, which sends the row to the per-pixel walk).
    const bool rising = c_end[1] >= c_end[0];
    const double c_low = std::min(c_end[0], c_end[1]), c_high = std::max(c_end[0], c_end[1]);
    const auto crossing = [&](double k) {
      if (k <= c_low) return rising ? ends[0] : ends[1];
      if (k >= c_high) return rising ? ends[1] : ends[0];
      const double x = (k * db - b) / (m - k * ds);
      return x >= 0 ? (x <= ends[1] ? x : ends[1]) : (x < 0 ? 0.0 : std::nan(""));
    };
    bool whole_row = false;
    for_each_break(linear, group, mins[a], maxs[a], c_low - error, c_high + error,
                   [&](double from, double to) {
                     const double k0 = from - error, k1 = to + error;
                     const double x0 = crossing(k0), x1 = crossing(k1);
                     if (!(x0 >= 0) || !(x1 >= 0)) {
                       whole_row = true;
                       return;
                     }
                     // One pixel more each side for the rounding of the crossings, then checked:
                     // the pixels beyond either end of the range are outside the band.
                     int first = std::max(0, static_cast<int>(std::min(x0, x1)) - 1);
                     int last = std::min(width - 1, static_cast<int>(std::max(x0, x1)) + 1);
                     // c(x) within [k0, k1], cross-multiplied by D(x) < 0.
                     const auto in_band = [&](int x) {
                       const double n = b + m * x, d = db + ds * x;
                       return !(n > k0 * d || n < k1 * d);
                     };
                     for (int step = 0; first > 0 && in_band(first); ++step, --first) {
                       if (step == 4) {
                         whole_row = true;
                         return;
                       }
                     }
                     for (int step = 0; last < width - 1 && in_band(last); ++step, ++last) {
                       if (step == 4) {
                         whole_row = true;
                         return;
                       }
                     }
                     ranges.push_back({first, last + 1});
                   });
    if (whole_row) return false;
  }
  // The ranges merged, and one pixel of each stretch between them.
  std::sort(ranges.begin(), ranges.end(),
            [](PixelRange p, PixelRange q) { return p.begin < q.begin; });
  // Each range's pixels and the next stretch's first, in one call of the taps.
  int x = 0;
  std::size_t i = 0;
  while (x < width) {
    int end = x;
    if (i < ranges.size() && ranges[i].begin <= x) {
      for (; i < ranges.size() && ranges[i].begin <= end; ++i) end = std::max(end, ranges[i].end);
    }
    const int stop = std::min(width, end + 1);
    add_pixels<S>(plan, r, taps, x, stop, t, adder);
    x = i < ranges.size() ? std::max(stop, ranges[i].begin) : width;
  }
  return true;
}

template <bool kByRanges>
void footprint_of(const SlabGeometry& g, const Viewer& viewer, Scheme scheme, int tile_size,
                  Footprint& footprint) {
  validate(g);
  validate(g, viewer);
  if (needs_depth(scheme)) {
    throw Error("the " + to_string(scheme) +
                " scheme's footprint depends on the depth maps: compute_depth_footprint takes "
                "the range of their disparities");
  }
  const TileGrid grid(g.image_width, g.image_height, tile_size);
  footprint.reset(g.camera_count(), grid);
  // Tile column of each pixel column and tile row of each pixel row, to avoid a division per tap;
  // kept per thread, so that a thread computing footprints allocates them once.
  thread_local std::vector<int> tile_column, tile_row;
  thread_local std::vector<PixelRange> ranges;
  tile_column.resize(static_cast<std::size_t>(g.image_width));
  tile_row.resize(static_cast<std::size_t>(g.image_height));
  for (int x = 0; x < g.image_width; ++x) tile_column[static_cast<std::size_t>(x)] = x / tile_size;
  for (int y = 0; y < g.image_height; ++y)
    tile_row[static_cast<std::size_t>(y)] = (y / tile_size) * grid.tiles_x();
  const detail::FramePlan plan = detail::make_frame_plan(g, viewer);
  detail::dispatch_scheme(scheme, [&]<Scheme S>() {
    // The renderer's own taps, computed by the loops of its instruction set (any set gives the
    // same taps; this one is the fastest) and read straight from their arrays.
    const detail::ChunkTapsFunction taps = detail::chunk_loops(S).taps;
    detail::ChunkTaps t;
    CellAdder<S> adder{g, tile_column, tile_row, footprint, plan.refocused, {}};
    adder.last.fill(-1);
    for (int y = 0; y < plan.height; ++y) {
      const detail::RowForms forms = detail::row_forms(plan, y, S);
      if (kByRanges && add_row_by_ranges<S>(plan, forms, tile_size, taps, t, adder, ranges)) {
        continue;
      }
      add_pixels<S>(plan, forms, taps, 0, plan.width, t, adder);
    }
  });
}

}  // namespace

Footprint compute_footprint(const SlabGeometry& g, const Viewer& viewer, Scheme scheme,
                            int tile_size) {
  Footprint footprint;
  compute_footprint(g, viewer, scheme, tile_size, footprint);
  return footprint;
}

void compute_footprint(const SlabGeometry& g, const Viewer& viewer, Scheme scheme, int tile_size,
                       Footprint& footprint) {
  footprint_of<true>(g, viewer, scheme, tile_size, footprint);
}

void walk_footprint(const SlabGeometry& g, const Viewer& viewer, Scheme scheme, int tile_size,
                    Footprint& footprint) {
  footprint_of<false>(g, viewer, scheme, tile_size, footprint);
}

}  // namespace lf
