#include "fixture.h"
#include "render/footprint.h"
#include "render/render.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("rendering from tiles gives the pixels of rendering from whole images") {
  const testing::TestLightField lf = testing::noise_light_field(testing::small_geometry(), 5);
  const SlabGeometry& g = lf.geometry;
  for (const int tile_size : {5, 8, 64}) {
    const TileGrid grid(g.image_width, g.image_height, tile_size);
    std::vector<Image> tiles;
    for (int c = 0; c < g.camera_count(); ++c) {
      for (int t = 0; t < grid.count(); ++t) {
        const TileRect r = grid.rect(t);
        tiles.push_back(crop(lf.images[static_cast<std::size_t>(c)], r.x, r.y, r.width, r.height));
      }
    }
    for (const Scheme scheme : kPlaneSchemes) {
      for (const Vec3 eye : {Vec3{0.2, -0.1, 7}, Vec3{-0.8, 0.5, 2}, Vec3{0.1, 0.1, -1.5}}) {
        CAPTURE(tile_size);
        CAPTURE(to_string(scheme));
        Viewer viewer = default_viewer(g, eye, 37, 29);
        viewer.focal_disparity = eye.x > 0 ? 0.0 : eye.z > 0 ? 1.7 : -2.4;  // and refocused
        RenderOptions options;
        options.scheme = scheme;
        options.background = {3, 2, 1};
        Image whole;
        render(lf.view(), viewer, options, whole);
        // Only the footprint's tiles present.
        const Footprint footprint = compute_footprint(g, viewer, scheme, tile_size);
        TiledLightFieldView view{g, grid, std::vector<const std::uint8_t*>(tiles.size(), nullptr)};
        for (const TileId id : footprint.tiles()) {
          const auto index = static_cast<std::size_t>(id.camera) * grid.count() + id.tile;
          view.tiles[index] = tiles[index].pixels.data();
        }
        Image tiled;
        render(view, viewer, options, tiled);
        CHECK(tiled.pixels == whole.pixels);
      }
    }
  }
}

}  // namespace
}  // namespace lf
