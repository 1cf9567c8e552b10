// Rendering from tiles: the fast path's portable chunk loop (blend.h's render_chunk), with each
// sample found in the tile that holds it; column and row lookup tables replace the divisions.
// The portable loop only: on-demand clients render small frames, and the pixels are identical to
// render() of the same data whatever loop either uses. The lookup tables are kept per thread, so
// a thread rendering frame after frame (a server loop) allocates nothing once it has seen its
// largest images. Into RGB8, or into YCbCr planes through a row band (ycc.h) with the vector
// conversion of simd_level().
#include <algorithm>
#include <vector>

#include "common/error.h"
#include "render/blend.h"
#include "render/kernel.h"
#include "render/loops.h"
#include "render/render.h"

namespace lf {
namespace {

// blend.h's sources over separately stored tiles.
struct TiledSources {
  const std::uint8_t* const* tiles;  // camera-major, grid.count() per camera
  int cameras_u;
  int per_camera;
  const int* tile_of_column;  // per raster column: its tile column
  const int* offset_in_row;   // per raster column: byte offset inside the tile's row
  const int* tile_of_row;     // per raster row: the first tile of its tile row
  const int* row_in_tile;     // per raster row: the row inside its tile
  const int* pitch;           // per tile column: the tile's row bytes
};

// Raster pixel (x, y) of camera (j, k), as blend.h's camera_pixel finds it in whole images.
const std::uint8_t* camera_pixel(const TiledSources& src, int j, int k, int x, int y) {
  const int column = src.tile_of_column[x];
  const std::uint8_t* tile =
      src.tiles[static_cast<std::size_t>(k * src.cameras_u + j) * src.per_camera +
                src.tile_of_row[y] + column];
  return tile + static_cast<std::size_t>(src.row_in_tile[y]) * src.pitch[column] +
         src.offset_in_row[x];
}

// Checks the light field and the viewer, and returns its sources over the calling thread's lookup
// tables.
TiledSources tiled_sources(const TiledLightFieldView& lf, const Viewer& viewer, Scheme scheme) {
  const SlabGeometry& g = lf.geometry;
  validate(g);
  validate(g, viewer);
  if (needs_depth(scheme)) {
    throw Error("the " + to_string(scheme) +
                " scheme renders from light fields held whole, not from separately stored tiles");
  }
  if (lf.tiles.size() != static_cast<std::size_t>(g.camera_count()) * lf.grid.count()) {
    throw Error("tiled light field has " + std::to_string(lf.tiles.size()) +
                " tiles, geometry and grid need " +
                std::to_string(g.camera_count() * lf.grid.count()));
  }
  const TileGrid& grid = lf.grid;
  thread_local std::vector<int> tile_of_column, offset_in_row, tile_of_row, row_in_tile, pitch;
  tile_of_column.resize(static_cast<std::size_t>(g.image_width));
  offset_in_row.resize(tile_of_column.size());
  tile_of_row.resize(static_cast<std::size_t>(g.image_height));
  row_in_tile.resize(tile_of_row.size());
  pitch.resize(static_cast<std::size_t>(grid.tiles_x()));
  for (int x = 0; x < g.image_width; ++x) {
    tile_of_column[static_cast<std::size_t>(x)] = x / grid.tile_size();
    offset_in_row[static_cast<std::size_t>(x)] = 3 * (x % grid.tile_size());
  }
  for (int y = 0; y < g.image_height; ++y) {
    tile_of_row[static_cast<std::size_t>(y)] = (y / grid.tile_size()) * grid.tiles_x();
    row_in_tile[static_cast<std::size_t>(y)] = y % grid.tile_size();
  }
  for (int tx = 0; tx < grid.tiles_x(); ++tx)
    pitch[static_cast<std::size_t>(tx)] = 3 * grid.rect(tx).width;
  return {lf.tiles.data(),      g.cameras_u,        grid.count(),       tile_of_column.data(),
          offset_in_row.data(), tile_of_row.data(), row_in_tile.data(), pitch.data()};
}

// Row y of the frame into `row`.
template <Scheme S>
void render_row(const TiledSources& src, const detail::FramePlan& plan, Rgb8 background, int y,
                detail::ChunkTaps& t, std::uint8_t* row) {
  const detail::RowForms forms = detail::row_forms(plan, y, S);
  for (int x0 = 0; x0 < plan.width; x0 += detail::kChunk) {
    detail::render_chunk<S>(plan, forms, x0, std::min(detail::kChunk, plan.width - x0), t, src,
                            background, row + 3 * x0);
  }
}

}  // namespace

void render(const TiledLightFieldView& lf, const Viewer& viewer, const RenderOptions& options,
            Image& out) {
  const TiledSources src = tiled_sources(lf, viewer, options.scheme);
  if (out.width != viewer.width || out.height != viewer.height)
    out = Image(viewer.width, viewer.height);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  detail::dispatch_scheme(options.scheme, [&]<Scheme S>() {
    detail::ChunkTaps t;
    for (int y = 0; y < viewer.height; ++y)
      render_row<S>(src, plan, options.background, y, t, out.row(y));
  });
}

void render(const TiledLightFieldView& lf, const Viewer& viewer, const RenderOptions& options,
            YuvImage& out) {
  const TiledSources src = tiled_sources(lf, viewer, options.scheme);
  out.reshape(viewer.width, viewer.height, out.subsampling);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  detail::dispatch_scheme(options.scheme, [&]<Scheme S>() {
    detail::ChunkTaps t;
    detail::render_ycc_rows(
        detail::ycc_loops(), 0, viewer.height,
        [&](int y, std::uint8_t* row) { render_row<S>(src, plan, options.background, y, t, row); },
        out);
  });
}

}  // namespace lf
