// Rendering from tiles: the fast path's portable chunk loops (blend.h's render_chunk,
// depth_kernel.h's render_depth_chunk), with each sample and map value found in the tile that holds
// it; column and row lookup tables replace the divisions. The portable loop only: on-demand clients
// render small frames, and the pixels are identical to render() of the same data whatever loop
// either uses. The lookup tables are kept per thread, so a thread rendering frame after frame (a
// server loop) allocates nothing once it has seen its largest images. Into RGB8, or into YCbCr
// planes through a row band (ycc.h) with the vector conversion of simd_level().
#include <algorithm>
#include <vector>

#include "common/error.h"
#include "render/blend.h"
#include "render/depth_kernel.h"
#include "render/depth_map.h"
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

// The disparity maps' tiles (TiledLightFieldView::disparity_tiles), as depth_kernel.h's
// DepthSources finds values in whole maps.
struct TiledMaps {
  const float* const* tiles;  // camera-major, grid.count() per camera
  int per_camera;
  const int* tile_of_column;  // TiledSources's
  const int* column_in_tile;  // per raster column: its column inside its tile
  const int* tile_of_row;     // TiledSources's
  const int* row_in_tile;     // TiledSources's
  const int* width;           // per tile column: the tile's width, its rows' values
  float shear_ratio;
};

// Camera `camera`'s map tiles, and its value (x, y), as depth_kernel.h finds them in whole maps.
struct TiledMap {
  const float* const* tiles;  // the camera's first
  const TiledMaps* maps;
};
TiledMap camera_map(const TiledMaps& maps, int camera) {
  return {maps.tiles + static_cast<std::size_t>(camera) * maps.per_camera, &maps};
}
float map_value(const TiledMap& map, int x, int y) {
  const TiledMaps& m = *map.maps;
  const int column = m.tile_of_column[x];
  const float* tile = map.tiles[m.tile_of_row[y] + column];
  return tile[static_cast<std::size_t>(m.row_in_tile[y]) * m.width[column] + m.column_in_tile[x]];
}

// The lookup tables of the light field rendered last on this thread.
struct LookupTables {
  std::vector<int> tile_of_column, offset_in_row, column_in_tile, tile_of_row, row_in_tile, pitch,
      width;
};
thread_local LookupTables tables;

// Checks the light field and the viewer, fills the calling thread's lookup tables and returns the
// images' sources over them.
TiledSources tiled_sources(const TiledLightFieldView& lf, const Viewer& viewer, Scheme scheme) {
  const SlabGeometry& g = lf.geometry;
  validate(g);
  validate(g, viewer);
  if (lf.tiles.size() != static_cast<std::size_t>(g.camera_count()) * lf.grid.count()) {
    throw Error("tiled light field has " + std::to_string(lf.tiles.size()) +
                " tiles, geometry and grid need " +
                std::to_string(g.camera_count() * lf.grid.count()));
  }
  check_depth(lf, scheme);
  const TileGrid& grid = lf.grid;
  LookupTables& l = tables;
  l.tile_of_column.resize(static_cast<std::size_t>(g.image_width));
  l.offset_in_row.resize(l.tile_of_column.size());
  l.column_in_tile.resize(l.tile_of_column.size());
  l.tile_of_row.resize(static_cast<std::size_t>(g.image_height));
  l.row_in_tile.resize(l.tile_of_row.size());
  l.pitch.resize(static_cast<std::size_t>(grid.tiles_x()));
  l.width.resize(l.pitch.size());
  for (int x = 0; x < g.image_width; ++x) {
    const auto i = static_cast<std::size_t>(x);
    l.tile_of_column[i] = x / grid.tile_size();
    l.column_in_tile[i] = x % grid.tile_size();
    l.offset_in_row[i] = 3 * l.column_in_tile[i];
  }
  for (int y = 0; y < g.image_height; ++y) {
    l.tile_of_row[static_cast<std::size_t>(y)] = (y / grid.tile_size()) * grid.tiles_x();
    l.row_in_tile[static_cast<std::size_t>(y)] = y % grid.tile_size();
  }
  for (int tx = 0; tx < grid.tiles_x(); ++tx) {
    l.width[static_cast<std::size_t>(tx)] = grid.rect(tx).width;
    l.pitch[static_cast<std::size_t>(tx)] = 3 * l.width[static_cast<std::size_t>(tx)];
  }
  return {
      lf.tiles.data(),        g.cameras_u,          grid.count(),         l.tile_of_column.data(),
      l.offset_in_row.data(), l.tile_of_row.data(), l.row_in_tile.data(), l.pitch.data()};
}

// The maps' sources over the lookup tables tiled_sources() filled.
TiledMaps tiled_maps(const TiledLightFieldView& lf) {
  const LookupTables& l = tables;
  return {lf.disparity_tiles.data(),
          lf.grid.count(),
          l.tile_of_column.data(),
          l.column_in_tile.data(),
          l.tile_of_row.data(),
          l.row_in_tile.data(),
          l.width.data(),
          static_cast<float>(row_disparity_ratio(lf.geometry))};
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

// Calls frame(render_row) once, render_row(y, row) rendering row y of the frame into `row` with the
// loop of the scheme: a plane scheme's (blend.h) or the depth-corrected one's (depth_kernel.h).
template <class Frame>
void with_rows(const TiledLightFieldView& lf, const TiledSources& src,
               const detail::FramePlan& plan, const RenderOptions& options, Frame&& frame) {
  if (needs_depth(options.scheme)) {
    const TiledMaps maps = tiled_maps(lf);
    detail::DepthChunk chunk;
    frame([&](int y, std::uint8_t* row) {
      const detail::RowForms forms = detail::row_forms(plan, y, options.scheme);
      for (int x0 = 0; x0 < plan.width; x0 += detail::kChunk) {
        detail::render_depth_chunk(plan, forms, x0, std::min(detail::kChunk, plan.width - x0),
                                   chunk, src, maps, options.background, row + 3 * x0);
      }
    });
    return;
  }
  detail::dispatch_scheme(options.scheme, [&]<Scheme S>() {
    detail::ChunkTaps t;
    frame(
        [&](int y, std::uint8_t* row) { render_row<S>(src, plan, options.background, y, t, row); });
  });
}

}  // namespace

void render(const TiledLightFieldView& lf, const Viewer& viewer, const RenderOptions& options,
            Image& out) {
  const TiledSources src = tiled_sources(lf, viewer, options.scheme);
  if (out.width != viewer.width || out.height != viewer.height)
    out = Image(viewer.width, viewer.height);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  with_rows(lf, src, plan, options, [&](const auto& render_row) {
    for (int y = 0; y < viewer.height; ++y) render_row(y, out.row(y));
  });
}

void render(const TiledLightFieldView& lf, const Viewer& viewer, const RenderOptions& options,
            YuvImage& out) {
  const TiledSources src = tiled_sources(lf, viewer, options.scheme);
  out.reshape(viewer.width, viewer.height, out.subsampling);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  with_rows(lf, src, plan, options, [&](const auto& render_row) {
    detail::render_ycc_rows(detail::ycc_loops(), 0, viewer.height, render_row, out);
  });
}

}  // namespace lf
