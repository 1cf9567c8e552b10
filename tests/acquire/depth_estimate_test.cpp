// Depth from the images: the plane sweep recovering the exact depth of tiny scenes of textured
// fronto-parallel planes (exact images and exact depth, no ray tracer), occlusion awareness at a
// plane's edge, the error measures on constructed maps, and refused options.
#include "acquire/depth_estimate.h"

#include <chrono>
#include <cmath>
#include <limits>

#include "acquire/depth_error.h"
#include "common/error.h"
#include "render/depth_map.h"
#include "testing/testing.h"

namespace lf {
namespace {

constexpr float kFar = std::numeric_limits<float>::infinity();

// 5 x 5 cameras of 64 x 64 px; du / ds = 3.2, so depth 5 is disparity 0.64, depth 3.4 -0.56.
SlabGeometry tiny_geometry() {
  SlabGeometry g;
  g.cameras_u = g.cameras_v = 5;
  g.camera_spacing_u = g.camera_spacing_v = 0.1;
  g.focal_distance = 4;
  g.image_width = g.image_height = 64;
  g.pixel_pitch_s = g.pixel_pitch_t = 2.0 / 64;
  return g;
}

// A fronto-parallel rectangle at z = -depth with a smooth texture of its own (sines of a few
// pixels' period, different per layer and channel); the last layer of a scene fills every ray.
struct Layer {
  double depth = 5;
  double x0 = -1e9, x1 = 1e9, y0 = -1e9, y1 = 1e9;
  double phase = 0;
  double scale = 1;  // the texture's size: a far layer's scaled up keeps its period in pixels
  Rgb8 texture(double x, double y) const {
    x /= scale;
    y /= scale;
    const auto level = [](double v) { return static_cast<std::uint8_t>(128 + 60 * v); };
    return {level(std::sin(23 * x + phase) * std::cos(17 * y - phase)),
            level(std::cos(29 * x + 13 * y + 2 * phase)),
            level(std::sin(19 * y - 31 * x + 3 * phase))};
  }
};

// The images of a scene of layers (nearest first) and their exact depth maps.
struct LayerScene {
  SlabGeometry g = tiny_geometry();
  std::vector<Layer> layers;
  std::vector<Image> images;
  std::vector<std::vector<float>> depth;

  explicit LayerScene(std::vector<Layer> l) : layers(std::move(l)) {
    for (int k = 0; k < g.cameras_v; ++k) {
      for (int j = 0; j < g.cameras_u; ++j) {
        const Vec3 camera = g.camera_position(j, k);
        Image image(g.image_width, g.image_height);
        std::vector<float> z(static_cast<std::size_t>(g.image_width) * g.image_height, kFar);
        for (int y = 0; y < g.image_height; ++y) {
          for (int x = 0; x < g.image_width; ++x) {
            const Vec3 q = g.focal_point(x, y);
            for (const Layer& layer : layers) {
              const Vec3 p = camera + (q - camera) * (layer.depth / g.focal_distance);
              if (p.x < layer.x0 || p.x > layer.x1 || p.y < layer.y0 || p.y > layer.y1) continue;
              image.set(x, y, layer.texture(p.x, p.y));
              z[static_cast<std::size_t>(y) * g.image_width + x] = static_cast<float>(layer.depth);
              break;
            }
          }
        }
        images.push_back(std::move(image));
        depth.push_back(std::move(z));
      }
    }
  }

  LightFieldView view() const {
    LightFieldView v{g, {}, {}};
    for (const Image& image : images) v.images.push_back(image.pixels.data());
    return v;
  }

  // Every camera's estimate against the exact depth, and its time.
  DisparityError error_of(const DepthEstimateOptions& options, double* ms = nullptr) const {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<std::vector<float>> estimate = estimate_depth_maps(view(), options, 2);
    if (ms) {
      *ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                .count();
    }
    REQUIRE(estimate.size() == depth.size());
    DisparityError e;
    for (std::size_t c = 0; c < depth.size(); ++c) e.add(disparity_error(g, estimate[c], depth[c]));
    return e;
  }
};

DepthEstimateOptions options_for(const SlabGeometry& g) {
  DepthEstimateOptions o = default_depth_estimate_options(g, SceneFocus{4, 3, 6});
  return o;
}

void report(const std::string& what, const DisparityError& e) {
  MESSAGE(what << ": mean abs " << e.all.mean_abs() << " px, rms " << e.all.rms() << ", BadPix "
               << e.all.bad_fraction() << "; near edges " << e.near_edges.mean_abs() << " ("
               << e.near_edges.pixels << " px, BadPix " << e.near_edges.bad_fraction() << "), away "
               << e.away_from_edges.mean_abs() << " (BadPix " << e.away_from_edges.bad_fraction()
               << ")");
}

TEST_CASE("the sweep recovers a textured fronto-parallel plane's depth") {
  for (const double depth : {5.0, 3.4}) {
    CAPTURE(depth);
    const LayerScene scene({Layer{depth}});
    double ms = 0;
    const DisparityError e = scene.error_of(options_for(scene.g), &ms);
    report("plane at depth " + std::to_string(depth), e);
    MESSAGE("25 cameras of 64 x 64 px in " << ms << " ms");
    CHECK(e.all.pixels == 25u * 64 * 64);
    CHECK(e.near_edges.pixels == 0u);
    CHECK(e.all.mean_abs() < 0.02);
    CHECK(e.all.bad_fraction() < 0.02);
  }
}

TEST_CASE("depth estimates are depths in front of the cameras, infinitely far at du/ds") {
  // A backdrop 250 D away (disparity 3.187, its texture scaled to stay a few pixels per period)
  // and a sweep up to du / ds = 3.2: every estimate a positive depth, the backdrop's far away,
  // those that end on the last plane infinitely far.
  Layer far{1000};
  far.scale = 250;
  const LayerScene scene({far});
  DepthEstimateOptions o = options_for(scene.g);
  o.range = {-1, 3.2};
  o.planes = 43;
  const std::vector<std::vector<float>> maps = estimate_depth_maps(scene.view(), o, 2);
  std::size_t far_away = 0, all = 0;
  for (const std::vector<float>& map : maps) {
    for (const float z : map) {
      REQUIRE(z > 0);
      far_away += z > 100;
      ++all;
    }
  }
  CHECK(far_away > all * 9 / 10);
}

TEST_CASE("occlusion: both planes are found away from the edge, better with half-neighbourhoods") {
  // A square at depth 3.4 in front of a backdrop at 5: around its edges each camera sees
  // background its neighbours on one side do not.
  const LayerScene scene(
      {Layer{3.4, -0.45, 0.45, -0.45, 0.45, 1.0}, Layer{5, -1e9, 1e9, -1e9, 1e9, 2.0}});
  DepthEstimateOptions aware = options_for(scene.g);
  DepthEstimateOptions plain = aware;
  plain.occlusion_aware = false;
  const DisparityError a = scene.error_of(aware);
  const DisparityError p = scene.error_of(plain);
  report("half-neighbourhoods", a);
  report("all neighbours", p);
  REQUIRE(a.near_edges.pixels > 1000u);
  REQUIRE(a.away_from_edges.pixels > 40000u);
  CHECK(a.away_from_edges.mean_abs() < 0.03);
  CHECK(a.away_from_edges.bad_fraction() < 0.05);
  CHECK(a.near_edges.mean_abs() < p.near_edges.mean_abs());
  CHECK(a.near_edges.bad_fraction() < p.near_edges.bad_fraction());
}

TEST_CASE("disparity error: mean, RMS and BadPix, near discontinuities and away from them") {
  SlabGeometry g = tiny_geometry();
  g.image_width = 10;
  g.image_height = 4;
  const std::size_t pixels = 40;
  // Exact: columns 0..4 at disparity 0 (depth D), 5..8 at depth 5 (0.64), column 9 nothing.
  std::vector<float> exact(pixels), estimate(pixels);
  for (std::size_t i = 0; i < pixels; ++i) {
    const std::size_t x = i % 10;
    exact[i] = x < 5 ? 4.0f : x < 9 ? 5.0f : kFar;
  }
  // The estimate: exact, except 0.1 px too far at (0, 0) and 0.05 px too near at (6, 3).
  const auto depth_of = [&](double disparity) {
    return static_cast<float>(focal_depth_from_disparity(g, disparity));
  };
  estimate = exact;
  estimate[0] = depth_of(0.1);
  estimate[3 * 10 + 6] = depth_of(0.64 - 0.05);
  estimate[9] = 2.0f;  // where the exact depth is infinite: not counted
  const DisparityError e = disparity_error(g, estimate, exact);
  CHECK(e.all.pixels == 36u);
  CHECK(e.all.bad == 1u);
  CHECK(e.all.bad_fraction() == doctest::Approx(1.0 / 36));
  CHECK(e.all.mean_abs() == doctest::Approx(0.15 / 36).epsilon(1e-4));
  CHECK(e.all.rms() == doctest::Approx(std::sqrt((0.01 + 0.0025) / 36)).epsilon(1e-4));
  // The jumps at columns 4|5 and 8|9 make columns 2..9 near them: (6, 3) is near, (0, 0) away.
  CHECK(e.near_edges.pixels == 4u * 7);
  CHECK(e.away_from_edges.pixels == 4u * 2);
  CHECK(e.near_edges.bad == 0u);
  CHECK(e.near_edges.mean_abs() == doctest::Approx(0.05 / 28).epsilon(1e-4));
  CHECK(e.away_from_edges.bad == 1u);
  CHECK(e.away_from_edges.mean_abs() == doctest::Approx(0.1 / 8).epsilon(1e-4));
  DisparityError twice = e;
  twice.add(e);
  CHECK(twice.all.pixels == 72u);
  CHECK(twice.all.rms() == doctest::Approx(e.all.rms()));
  CHECK(DisparityErrorSums{}.mean_abs() == 0);

  CHECK_THROWS_WITH_AS(disparity_error(g, std::vector<float>(39, 4.0f), exact),
                       doctest::Contains("39 values"), Error);
  estimate[5] = -1;
  CHECK_THROWS_WITH_AS(disparity_error(g, estimate, exact),
                       doctest::Contains("not a depth in front of the cameras"), Error);
}

TEST_CASE("bad depth estimate options are refused, saying which") {
  const SlabGeometry g = tiny_geometry();
  const DepthEstimateOptions good = options_for(g);
  CHECK_NOTHROW(validate(g, good));
  const auto refused = [&](auto change, const char* message) {
    DepthEstimateOptions o = good;
    change(o);
    CHECK_THROWS_WITH_AS(validate(g, o), doctest::Contains(message), Error);
  };
  refused([](auto& o) { o.range = {1, 1}; }, "not a finite interval with min < max");
  refused([](auto& o) { o.range = {2, -2}; }, "not a finite interval");
  refused([](auto& o) { o.range.min_disparity = std::nan(""); }, "not a finite interval");
  refused([](auto& o) { o.range = {-2e4, 1}; }, "reaches beyond +-10000");
  refused([](auto& o) { o.range = {-1, 3.3}; }, "beyond du/ds = 3.2");
  refused([](auto& o) { o.planes = 2; }, "planes must be 3..1024, not 2");
  refused([](auto& o) { o.neighbourhood = 0; }, "neighbourhood must be 1..64");
  refused([](auto& o) { o.window = 17; }, "window must be 0..16");
  refused([](auto& o) { o.truncation = 0; }, "truncation must be a positive");
  // And a light field without the images the estimate reads.
  const LayerScene scene({Layer{5}});
  LightFieldView missing = scene.view();
  missing.images[7] = nullptr;
  CHECK_THROWS_WITH_AS(estimate_disparity_map(missing, 6, good),
                       doctest::Contains("camera 7's image is not loaded"), Error);
  CHECK_THROWS_WITH_AS(estimate_disparity_map(missing, 25, good), doctest::Contains("no camera 25"),
                       Error);
}

TEST_CASE("the default sweep covers the scene's depths and never beyond du/ds") {
  const SlabGeometry g = tiny_geometry();
  const DepthEstimateOptions known = default_depth_estimate_options(g, SceneFocus{4, 3, 6});
  CHECK(known.range.min_disparity < focal_disparity_from_depth(g, 3));
  CHECK(known.range.max_disparity > focal_disparity_from_depth(g, 6));
  CHECK(known.planes >= 16);
  CHECK(known.planes <= 128);
  const DepthEstimateOptions far = default_depth_estimate_options(g, SceneFocus{10, 5, 1e9});
  CHECK(far.range.max_disparity == doctest::Approx(3.2));
  CHECK_NOTHROW(validate(g, far));
  const DepthEstimateOptions unknown = default_depth_estimate_options(g, std::nullopt);
  CHECK(unknown.range.min_disparity == -2);
  CHECK(unknown.range.max_disparity == 2);
}

}  // namespace
}  // namespace lf
