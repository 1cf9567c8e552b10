#include "fixture.h"
#include "render/depth_map.h"
#include "render/footprint.h"
#include "render/render.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("rendering from tiles gives the pixels of rendering from whole images") {
  const testing::TestLightField lf = testing::noise_light_field(testing::small_geometry(), 5);
  const SlabGeometry& g = lf.geometry;
  for (const int tile_size : {5, 8, 64}) {
    const testing::TiledCopy tiles =
        testing::cut_into_tiles(DecodedLightField{g, lf.images, {}}, tile_size);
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
        // Only the footprint's tiles present, the others poison.
        const Footprint footprint = compute_footprint(g, viewer, scheme, tile_size);
        Image tiled;
        render(tiles.view(&footprint), viewer, options, tiled);
        CHECK(tiled.pixels == whole.pixels);
      }
    }
  }
}

TEST_CASE("depth-corrected from tiles gives the pixels of whole images and maps") {
  const testing::LayeredScene scene;
  const DecodedLightField lf = scene.light_field();
  const SlabGeometry& g = lf.geometry;
  const RenderOptions options{Scheme::kDepthCorrected, {3, 2, 1}, 1};
  for (const int tile_size : {5, 8, 64}) {  // 24 x 20 images: 8 divides one side, 5 the other
    const testing::TiledCopy tiles = testing::cut_into_tiles(lf, tile_size);
    const TiledLightFieldView view = tiles.view();
    for (const Vec3 eye : {Vec3{0.2, -0.1, 7}, Vec3{-0.8, 0.5, 2}, Vec3{1.7, -1.3, 4},
                           Vec3{0.1, 0.1, -1.5}, Vec3{0, 0, 6}}) {
      CAPTURE(tile_size);
      CAPTURE(eye.x);
      Viewer viewer = default_viewer(g, eye, 37, 29);
      viewer.focal_disparity = eye.z > 5 ? 1.3 : 0.0;  // does not apply, but is allowed
      Image whole, tiled;
      render(lf.view(), viewer, options, whole);
      render(view, viewer, options, tiled);
      CHECK(tiled.pixels == whole.pixels);
      for (const ChromaSubsampling subsampling :
           {ChromaSubsampling::k444, ChromaSubsampling::k420}) {
        YuvImage whole_yuv, tiled_yuv;
        whole_yuv.subsampling = tiled_yuv.subsampling = subsampling;
        render(lf.view(), viewer, options, whole_yuv);
        render(view, viewer, options, tiled_yuv);
        CHECK(tiled_yuv.data == whole_yuv.data);
      }
    }
  }
}

TEST_CASE("depth-corrected from tiles without the maps' tiles says why") {
  const testing::LayeredScene scene;
  DecodedLightField lf = scene.light_field();
  const Viewer viewer = default_viewer(lf.geometry, {0.1, 0.2, 6}, 16, 16);
  const RenderOptions options{Scheme::kDepthCorrected, {0, 0, 0}, 1};
  const testing::TiledCopy tiles = testing::cut_into_tiles(lf, 8);
  TiledLightFieldView view = tiles.view();
  Image frame;
  view.disparity_tiles.clear();
  CHECK_THROWS_WITH_AS(render(view, viewer, options, frame),
                       "the depth-corrected scheme needs depth maps, and this tiled light field "
                       "has no disparity-map tiles (lfgen synth writes them; lfgen depth DATASET "
                       "estimates them from the images)",
                       Error);
  view.disparity_tiles.resize(7);
  CHECK_THROWS_WITH_AS(render(view, viewer, options, frame),
                       "tiled light field has 7 disparity-map tiles, geometry and grid need 180",
                       Error);
  // The plane schemes do not read them.
  CHECK_NOTHROW(render(view, viewer, {Scheme::kQuadrilinear, {0, 0, 0}, 1}, frame));
}

}  // namespace
}  // namespace lf
