#include "scene/scene.h"

#include <limits>
#include <optional>
#include <random>

#include "common/error.h"
#include "common/image_metrics.h"
#include "render/depth_map.h"
#include "render/render.h"
#include "scene/acquire.h"
#include "scene/scene_json.h"
#include "testing/testing.h"

namespace lf {
namespace {

SlabGeometry tiny_geometry(int cameras, int pixels) {
  SlabGeometry g;
  g.cameras_u = g.cameras_v = cameras;
  g.camera_spacing_u = g.camera_spacing_v = 2.0 / (cameras - 1);
  g.focal_distance = 4;
  g.image_width = g.image_height = pixels;
  g.pixel_pitch_s = g.pixel_pitch_t = 2.0 / pixels;
  return g;
}

TEST_CASE("the hierarchy finds the same surfaces as testing every primitive") {
  for (const int primitives : {1, 10, 300, 3000}) {
    SceneSpec spec;
    spec.primitives = primitives;
    spec.seed = 5;
    const Scene scene(spec);
    CHECK(scene.primitive_count() == primitives + 1);
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 2000; ++i) {
      const Vec3 origin{u(rng) * 2, u(rng) * 2, 2 + u(rng)};
      const Vec3 target{u(rng), u(rng), -4 + 0.8 * u(rng)};
      const Vec3 a = scene.trace(origin, target - origin);
      const Vec3 b = scene.trace_without_hierarchy(origin, target - origin);
      REQUIRE(length(a - b) < 1e-12);
    }
  }
}

TEST_CASE("a scene is a pure function of its spec") {
  const SlabGeometry g = tiny_geometry(3, 24);
  SceneSpec spec;
  spec.primitives = 40;
  const Image a = acquire_camera_image(Scene(spec), g, 1, 2, 1);
  const Image b = acquire_camera_image(Scene(spec), g, 1, 2, 1);
  CHECK(a.pixels == b.pixels);
  spec.seed = 2;
  CHECK(acquire_camera_image(Scene(spec), g, 1, 2, 1).pixels != a.pixels);
  const SceneSpec back = scene_spec_from_json(to_json(spec));
  CHECK(back.seed == 2);
  CHECK(back.primitives == 40);
}

TEST_CASE("the ground truth from the centre camera's position is that camera's image") {
  const SlabGeometry g = tiny_geometry(3, 32);
  SceneSpec spec;
  spec.primitives = 60;
  const Scene scene(spec);
  const Image camera = acquire_camera_image(scene, g, 1, 1, 2);
  const Viewer viewer = default_viewer(g, g.camera_position(1, 1), g.image_width, g.image_height);
  const Image truth = ground_truth_view(scene, g, viewer, {0, 0, 0}, 2, 2);
  const ImageError e = compare_images(camera, truth);
  CHECK(e.max_abs <= 1);
}

TEST_CASE("ground truth pixels whose rays miss the slab get the background") {
  const SlabGeometry g = tiny_geometry(4, 16);
  const Scene scene(SceneSpec{});
  Viewer viewer = default_viewer(g, {0, 0, 8}, 40, 40);
  viewer.fov_y_degrees *= 3;  // the slab fills only the middle of the view
  const Image truth = ground_truth_view(scene, g, viewer, {255, 0, 255}, 1, 1);
  CHECK(truth.at(0, 0) == Rgb8{255, 0, 255});
  CHECK(truth.at(39, 39) == Rgb8{255, 0, 255});
  CHECK_FALSE(truth.at(20, 20) == Rgb8{255, 0, 255});
}

TEST_CASE("interpolating in (u,v) beats nearest against the ray-traced ground truth") {
  const SlabGeometry g = tiny_geometry(8, 64);
  SceneSpec spec;
  spec.primitives = 100;
  const Scene scene(spec);
  std::vector<Image> images;
  for (int k = 0; k < g.cameras_v; ++k) {
    for (int j = 0; j < g.cameras_u; ++j) images.push_back(acquire_camera_image(scene, g, j, k, 1));
  }
  LightFieldView view{g, {}};
  for (const Image& image : images) view.images.push_back(image.pixels.data());
  // Between cameras, where the schemes differ most.
  const Viewer viewer = default_viewer(g, {0.37, -0.21, 9}, 64, 64);
  const Image truth = ground_truth_view(scene, g, viewer, {0, 0, 0}, 1, 2);
  double psnr[4];
  for (const Scheme s : kPlaneSchemes) {
    Image frame;
    render(view, viewer, {s, {0, 0, 0}, 1}, frame);
    psnr[static_cast<int>(s)] = compare_images(frame, truth).psnr_db;
    MESSAGE(to_string(s) << ": " << psnr[static_cast<int>(s)] << " dB");
  }
  CHECK(psnr[static_cast<int>(Scheme::kUVBilinear)] >
        psnr[static_cast<int>(Scheme::kNearest)] + 0.5);
  CHECK(psnr[static_cast<int>(Scheme::kQuadrilinear)] >
        psnr[static_cast<int>(Scheme::kSTBilinear)]);
  CHECK(psnr[static_cast<int>(Scheme::kUVBilinear)] > 15);
}

// Camera (j, k)'s depth map: the depth of the first surface its ray through each pixel centre
// meets (render/depth_map.h), +infinity where none.
std::vector<float> exact_depth_map(const Scene& scene, const SlabGeometry& g, int j, int k) {
  std::vector<float> depth(static_cast<std::size_t>(g.image_width) * g.image_height);
  const Vec3 camera = g.camera_position(j, k);
  for (int y = 0; y < g.image_height; ++y) {
    for (int x = 0; x < g.image_width; ++x) {
      const std::optional<Vec3> hit = scene.first_hit(camera, g.focal_point(x, y) - camera);
      depth[static_cast<std::size_t>(y) * g.image_width + x] =
          hit ? static_cast<float>(-hit->z) : std::numeric_limits<float>::infinity();
    }
  }
  return depth;
}

TEST_CASE("the depth-corrected scheme beats quadrilinear against the ray-traced ground truth") {
  const int cameras = 8, pixels = 64, view_size = 96;
  const SlabGeometry g = tiny_geometry(cameras, pixels);
  SceneSpec spec;
  spec.primitives = 100;
  const Scene scene(spec);
  DecodedLightField lf{g, {}, {}};
  for (int k = 0; k < g.cameras_v; ++k) {
    for (int j = 0; j < g.cameras_u; ++j) {
      lf.images.push_back(acquire_camera_image(scene, g, j, k, 2));
      lf.disparities.push_back(disparity_map_from_depth(g, exact_depth_map(scene, g, j, k)));
    }
  }
  const LightFieldView view = lf.view();
  double quadrilinear = 0, corrected = 0;
  for (const Vec3 eye : {Vec3{0.37, -0.21, 9}, Vec3{-0.6, 0.45, 6}, Vec3{0.1, 0.8, 14}}) {
    const Viewer viewer = default_viewer(g, eye, view_size, view_size);
    const Image truth = ground_truth_view(scene, g, viewer, {0, 0, 0}, 2, 2);
    Image frame;
    render(view, viewer, {Scheme::kQuadrilinear, {0, 0, 0}, 1}, frame);
    quadrilinear += compare_images(frame, truth).psnr_db / 3;
    render(view, viewer, {Scheme::kDepthCorrected, {0, 0, 0}, 1}, frame);
    corrected += compare_images(frame, truth).psnr_db / 3;
  }
  MESSAGE("quadrilinear " << quadrilinear << " dB, depth-corrected " << corrected << " dB");
  CHECK(corrected >
        quadrilinear + 0.5);  // measured +1.1 dB here, +2.8 at the default 16 x 16 x 256
}

TEST_CASE("invalid scene specs are rejected") {
  SceneSpec spec;
  spec.primitives = 0;
  CHECK_THROWS_WITH_AS(Scene{spec}, doctest::Contains("out of range"), Error);
  spec = SceneSpec{};
  spec.depth = 5;
  CHECK_THROWS_WITH_AS(Scene{spec}, doctest::Contains("depth"), Error);
}

}  // namespace
}  // namespace lf
