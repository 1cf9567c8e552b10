// The depth-corrected scheme's footprint (footprint.h's compute_depth_footprint), from the
// kernel's own per-pixel decisions (depth_kernel.h) for every pixel of the frame.
//
// Per pixel whose ray meets the slab, the kernel reads only cameras of non-zero weight of the
// (u,v) cell (depth_cell), and of camera i only where it samples the ray's point of some
// disparity d: its map at the nearest pixel to (x + du_i d, y + dv_i d) for d = 0 (the first
// lookup) and for d a map value (the refinement, the visibility test), its image at the 2 x 2
// pixels from linear_tap of that point for d the surface, a map value. With the maps' values in
// [low, high], every such d is 0 or lies in [low, high]. The float position sample_position(c,
// move, d) is monotonic in d, and both linear_tap and nearest_index are monotonic in it, with the
// nearest pixel always the first tap or the one after it. So over any interval [a, b] of
// disparities the pixels read lie in the box from the first taps at a and b to the pixel after the
// larger: every tile that box meets is named, for the cameras of non-zero weight, as is the tile of
// the d = 0 lookup.
//
// The samples move along a line as d does, so one box over a wide range would hold tiles the line
// never crosses: the range is cut into pieces over which a sample moves by at most a quarter tile
// (|du| <= 1, |dv| <= |r| in the cell), each with its own box. At most kMaxPieces: a wider range
// takes longer pieces, still a superset, less tight. The time grows with the pieces (one piece
// costs about half the frame's render; for a range of 200 pixels per camera step four pieces cost
// twice that and name 0.2% more tiles than sixteen, in a third of their time).
//
// The plane footprint (compute_footprint of quadrilinear focused at d) is no substitute: its
// weights are fixed point, so it drops a camera or pixel whose weight is under 1/2048, which the
// depth kernel's float weights still read.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/error.h"
#include "render/depth_kernel.h"
#include "render/footprint.h"
#include "render/kernel.h"

namespace lf {
namespace {

constexpr int kMaxPieces = 4;

// The float disparities that bound the range's values outwards, cut into pieces: ends[0] ..
// ends[n].
struct Pieces {
  int count = 1;
  std::array<float, kMaxPieces + 1> ends{};
};

Pieces cut_range(DisparityRange range, double ratio, int tile_size) {
  if (!std::isfinite(range.low) || !std::isfinite(range.high) || range.low > range.high) {
    throw Error("disparity range [" + std::to_string(range.low) + ", " +
                std::to_string(range.high) + "] is not a finite range with low <= high");
  }
  constexpr float kInf = std::numeric_limits<float>::infinity();
  float low = static_cast<float>(range.low), high = static_cast<float>(range.high);
  if (static_cast<double>(low) > range.low) low = std::nextafter(low, -kInf);
  if (static_cast<double>(high) < range.high) high = std::nextafter(high, kInf);
  const double moved = (static_cast<double>(high) - low) * std::max(1.0, std::abs(ratio));
  const double piece = std::max(1.0, tile_size / 4.0);  // pixels a sample moves over one piece
  Pieces p;
  p.count = static_cast<int>(std::clamp(std::ceil(moved / piece), 1.0, double{kMaxPieces}));
  for (int i = 0; i <= p.count; ++i) {
    // Rounded to float, still non-decreasing; the ends exact.
    p.ends[static_cast<std::size_t>(i)] =
        static_cast<float>(low + (static_cast<double>(high) - low) * i / p.count);
  }
  p.ends[0] = low;
  p.ends[static_cast<std::size_t>(p.count)] = high;
  return p;
}

// One camera's tiles for one interval of disparities: tile columns and rows, inclusive.
struct TileBox {
  int camera = -1, column0 = 0, column1 = 0, row0 = 0, row1 = 0;
  friend bool operator==(const TileBox&, const TileBox&) = default;
};

struct Marker {
  const std::vector<int>& tile_column;  // per pixel column
  const std::vector<int>& tile_row;     // per pixel row: its tile row's first tile
  int tiles_x;
  Footprint& footprint;

  void add(const TileBox& b, TileBox& last) {
    if (b == last) return;  // neighbouring pixels nearly always read the same tiles
    last = b;
    for (int row = b.row0; row <= b.row1; row += tiles_x) {
      for (int column = b.column0; column <= b.column1; ++column)
        footprint.add(b.camera, row + column);
    }
  }
};

}  // namespace

void compute_depth_footprint(const SlabGeometry& g, const Viewer& viewer, DisparityRange range,
                             int tile_size, Footprint& footprint) {
  validate(g);
  validate(g, viewer);
  const TileGrid grid(g.image_width, g.image_height, tile_size);
  const auto ratio = static_cast<float>(row_disparity_ratio(g));
  const Pieces pieces = cut_range(range, ratio, tile_size);
  footprint.reset(g.camera_count(), grid);
  thread_local std::vector<int> tile_column, tile_row;
  tile_column.resize(static_cast<std::size_t>(g.image_width));
  tile_row.resize(static_cast<std::size_t>(g.image_height));
  for (int x = 0; x < g.image_width; ++x) tile_column[static_cast<std::size_t>(x)] = x / tile_size;
  for (int y = 0; y < g.image_height; ++y)
    tile_row[static_cast<std::size_t>(y)] = (y / tile_size) * grid.tiles_x();
  Marker marker{tile_column, tile_row, grid.tiles_x(), footprint};
  // The last box per cell camera, for d = 0 and per piece.
  std::array<std::array<TileBox, kMaxPieces + 1>, 4> last{};

  const detail::FramePlan plan = detail::make_frame_plan(g, viewer);
  const int width = g.image_width, height = g.image_height;
  const auto last_x = static_cast<float>(width - 1), last_y = static_cast<float>(height - 1);
  // An axis's pixels read over positions [p0, p1] (either order): from the first tap of the lower
  // to the one after the first tap of the higher.
  const auto span = [](float p0, float p1, int n, int& first, int& final) {
    first = detail::linear_tap(std::min(p0, p1), n).first;
    final = detail::linear_tap(std::max(p0, p1), n).first + 1;
  };
  detail::DepthChunk c;
  for (int y = 0; y < plan.height; ++y) {
    const detail::RowForms forms = detail::row_forms(plan, y, Scheme::kDepthCorrected);
    for (int x0 = 0; x0 < plan.width; x0 += detail::kChunk) {
      const int n = std::min(detail::kChunk, plan.width - x0);
      detail::depth_coordinates(plan, forms, x0, n, c);
      for (int p = 0; p < n; ++p) {
        if (!c.inside[p]) continue;
        const float x = c.x[p], yc = c.y[p];
        const detail::DepthCell cell =
            detail::depth_cell(g.cameras_u, g.cameras_v, ratio, c.u[p], c.v[p]);
        for (int i = 0; i < 4; ++i) {
          if (!(cell.weight[i] > 0)) continue;
          const int camera = cell.k[i] * g.cameras_u + cell.j[i];
          auto& camera_last = last[static_cast<std::size_t>(i)];
          // The first lookup, at d = 0.
          const int column = tile_column[static_cast<std::size_t>(
              detail::nearest_index(detail::sample_position(x, cell.du[i], 0.0f), last_x))];
          const int row = tile_row[static_cast<std::size_t>(
              detail::nearest_index(detail::sample_position(yc, cell.dv[i], 0.0f), last_y))];
          marker.add({camera, column, column, row, row}, camera_last[0]);
          for (int piece = 0; piece < pieces.count; ++piece) {
            const float a = pieces.ends[static_cast<std::size_t>(piece)];
            const float b = pieces.ends[static_cast<std::size_t>(piece + 1)];
            int x_first, x_final, y_first, y_final;
            span(detail::sample_position(x, cell.du[i], a),
                 detail::sample_position(x, cell.du[i], b), width, x_first, x_final);
            span(detail::sample_position(yc, cell.dv[i], a),
                 detail::sample_position(yc, cell.dv[i], b), height, y_first, y_final);
            marker.add({camera, tile_column[static_cast<std::size_t>(x_first)],
                        tile_column[static_cast<std::size_t>(x_final)],
                        tile_row[static_cast<std::size_t>(y_first)],
                        tile_row[static_cast<std::size_t>(y_final)]},
                       camera_last[static_cast<std::size_t>(piece + 1)]);
          }
        }
      }
    }
  }
}

}  // namespace lf
