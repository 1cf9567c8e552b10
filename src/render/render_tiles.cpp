// Rendering from tiles: the fast path's per-pixel decisions (kernel.h), with each sample's
// address found through the tile that holds it. Column and row lookup tables replace the
// divisions.
#include <vector>

#include "common/error.h"
#include "render/kernel.h"
#include "render/render.h"

namespace lf {

void render(const TiledLightFieldView& lf, const Viewer& viewer, const RenderOptions& options, Image& out) {
  const SlabGeometry& g = lf.geometry;
  validate(g);
  validate(g, viewer);
  if (lf.tiles.size() != static_cast<std::size_t>(g.camera_count()) * lf.grid.count()) {
    throw Error("tiled light field has " + std::to_string(lf.tiles.size()) + " tiles, geometry and grid need " +
                std::to_string(g.camera_count() * lf.grid.count()));
  }
  if (out.width != viewer.width || out.height != viewer.height) out = Image(viewer.width, viewer.height);
  const TileGrid& grid = lf.grid;
  // Per image column: the tile column and the byte offset inside the tile's row; per image
  // row: the first tile of its tile row and the row inside the tile; per tile column: the
  // tile's row pitch in bytes.
  std::vector<int> tile_of_column(static_cast<std::size_t>(g.image_width)), offset_in_row(static_cast<std::size_t>(g.image_width));
  std::vector<int> tile_of_row(static_cast<std::size_t>(g.image_height)), row_in_tile(static_cast<std::size_t>(g.image_height));
  std::vector<int> pitch(static_cast<std::size_t>(grid.tiles_x()));
  for (int x = 0; x < g.image_width; ++x) {
    tile_of_column[static_cast<std::size_t>(x)] = x / grid.tile_size();
    offset_in_row[static_cast<std::size_t>(x)] = 3 * (x % grid.tile_size());
  }
  for (int y = 0; y < g.image_height; ++y) {
    tile_of_row[static_cast<std::size_t>(y)] = (y / grid.tile_size()) * grid.tiles_x();
    row_in_tile[static_cast<std::size_t>(y)] = y % grid.tile_size();
  }
  for (int tx = 0; tx < grid.tiles_x(); ++tx) pitch[static_cast<std::size_t>(tx)] = 3 * grid.rect(tx).width;

  const detail::FramePlan plan = detail::make_frame_plan(g, viewer);
  const std::uint8_t* const* tiles = lf.tiles.data();
  const int per_image = grid.count();
  const Rgb8 bg = options.background;
  detail::dispatch_scheme(options.scheme, [&]<Scheme S>() {
    for (int y = 0; y < viewer.height; ++y) {
      std::uint8_t* row = out.row(y);
      detail::for_each_pixel_in_row<S>(
          plan, y,
          [&](int x) {
            std::uint8_t* p = row + 3 * x;
            p[0] = bg.r;
            p[1] = bg.g;
            p[2] = bg.b;
          },
          [&](int x, const detail::AxisTaps& u, const detail::AxisTaps& v, const detail::AxisTaps& s,
              const detail::AxisTaps& t) {
            float sum0 = 0, sum1 = 0, sum2 = 0;
            for (int iv = 0; iv < v.count; ++iv) {
              for (int iu = 0; iu < u.count; ++iu) {
                const std::uint8_t* const* camera = tiles + static_cast<std::size_t>(v.index[iv] * g.cameras_u + u.index[iu]) * per_image;
                const float w_uv = u.weight[iu] * v.weight[iv];
                for (int it = 0; it < t.count; ++it) {
                  const auto ty = static_cast<std::size_t>(t.index[it]);
                  const float w_uvt = w_uv * t.weight[it];
                  for (int is = 0; is < s.count; ++is) {
                    const auto sx = static_cast<std::size_t>(s.index[is]);
                    const int column = tile_of_column[sx];
                    const std::uint8_t* q = camera[tile_of_row[ty] + column] +
                                            static_cast<std::size_t>(row_in_tile[ty]) * pitch[static_cast<std::size_t>(column)] +
                                            offset_in_row[sx];
                    const float w = w_uvt * s.weight[is];
                    sum0 += w * q[0];
                    sum1 += w * q[1];
                    sum2 += w * q[2];
                  }
                }
              }
            }
            std::uint8_t* p = row + 3 * x;
            p[0] = static_cast<std::uint8_t>(std::min(sum0 + 0.5f, 255.0f));
            p[1] = static_cast<std::uint8_t>(std::min(sum1 + 0.5f, 255.0f));
            p[2] = static_cast<std::uint8_t>(std::min(sum2 + 0.5f, 255.0f));
          });
    }
  });
}

}  // namespace lf
