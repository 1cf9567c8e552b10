#include "render/render.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "common/error.h"
#include "common/image_metrics.h"
#include "fixture.h"
#include "render/blend.h"
#include "render/frame_cost.h"
#include "render/kernel.h"
#include "render/loops.h"
#include "render/reference.h"
#include "render/simd.h"
#include "testing/testing.h"

namespace lf {
namespace {

// Views from around the slab: on axis, off axis, close, far, between the planes, tilted.
std::vector<Viewer> sample_viewers(const SlabGeometry& g, int width, int height) {
  std::vector<Viewer> out;
  const Vec3 eyes[] = {{0, 0, 12},      {0.7, -0.4, 6},    {-1.1, 0.9, 2.5},
                       {0.2, 0.3, 0.5}, {0.1, -0.1, -1.0}, {1.4, 1.0, 20}};
  for (const Vec3 eye : eyes) {
    Viewer v = default_viewer(g, eye, width, height);
    v.fov_y_degrees *= 1.3;  // see the slab's edges too
    out.push_back(v);
  }
  Viewer tilted = default_viewer(g, {0.5, 0.5, 8}, width, height);
  tilted.look_at = {-0.6, 0.4, -g.focal_distance};
  tilted.up = {0.3, 1, 0.1};
  tilted.fov_y_degrees = 25;
  out.push_back(tilted);
  return out;
}

TEST_CASE("fast path matches the reference within 1 per channel, every scheme, any focal plane") {
  const testing::TestLightField lf = testing::noise_light_field(testing::small_geometry(), 7);
  for (const double disparity : {0.0, 0.6, -1.3, 3.7, -9.0}) {
    for (const Scheme scheme : kPlaneSchemes) {
      for (Viewer viewer : sample_viewers(lf.geometry, 61, 47)) {
        viewer.focal_disparity = disparity;
        CAPTURE(disparity);
        CAPTURE(to_string(scheme));
        CAPTURE(viewer.eye.x);
        CAPTURE(viewer.eye.z);
        RenderOptions options;
        options.scheme = scheme;
        options.background = {10, 20, 30};
        Image fast;
        render(lf.view(), viewer, options, fast);
        const testing::Agreement a =
            testing::compare_with_reference(lf.view(), viewer, options, fast);
        CHECK_MESSAGE(a.mismatched == 0, a.first_mismatch);
        CHECK(a.covered > 0);
        // (A refocused pixel near a half-way point is ambiguous for each camera it reads.)
        CHECK(a.ambiguous * (disparity == 0 ? 100 : 50) <= a.pixels);
      }
    }
  }
}

TEST_CASE("an eye on a camera centre in the camera plane reproduces that camera's image") {
  // A 3x3 grid's centre camera sees a symmetric frustum, which a viewer can express exactly.
  SlabGeometry g = testing::small_geometry();
  g.cameras_u = 3;
  g.cameras_v = 3;
  g.pixel_pitch_t = g.pixel_pitch_s;
  const testing::TestLightField lf = testing::noise_light_field(g, 11);
  const Viewer viewer = default_viewer(g, g.camera_position(1, 1), g.image_width, g.image_height);
  for (const Scheme scheme : kPlaneSchemes) {
    CAPTURE(to_string(scheme));
    RenderOptions options;
    options.scheme = scheme;
    Image fast, reference;
    render(lf.view(), viewer, options, fast);
    render_reference(lf.view(), viewer, options, reference);
    CHECK(fast.pixels == lf.images[4].pixels);
    const testing::Agreement a = testing::compare_with_reference(lf.view(), viewer, options, fast);
    CHECK_MESSAGE(a.mismatched == 0, a.first_mismatch);
  }
}

TEST_CASE("every camera's own view reproduces its image exactly, every scheme") {
  SlabGeometry g = testing::small_geometry();
  g.pixel_pitch_t = g.pixel_pitch_s;
  const testing::TestLightField lf = testing::noise_light_field(g, 12);
  for (const Scheme scheme : kPlaneSchemes) {
    RenderOptions options;
    options.scheme = scheme;
    for (int k = 0; k < g.cameras_v; ++k) {
      for (int j = 0; j < g.cameras_u; ++j) {
        CAPTURE(to_string(scheme));
        CAPTURE(j);
        CAPTURE(k);
        const Viewer viewer = camera_viewer(g, g.camera_position(j, k));
        Image fast, reference;
        render(lf.view(), viewer, options, fast);
        render_reference(lf.view(), viewer, options, reference);
        const auto& image = lf.images[static_cast<std::size_t>(g.camera_index(j, k))].pixels;
        CHECK(fast.pixels == image);
        CHECK(reference.pixels == image);
        CHECK(compute_footprint(g, viewer, scheme, 8).images() ==
              std::vector<int>{g.camera_index(j, k)});
      }
    }
  }
}

TEST_CASE("a camera's own view is its image on any focal plane") {
  SlabGeometry g = testing::small_geometry();
  g.pixel_pitch_t = g.pixel_pitch_s;
  const testing::TestLightField lf = testing::noise_light_field(g, 13);
  for (const Scheme scheme : kPlaneSchemes) {
    RenderOptions options;
    options.scheme = scheme;
    Viewer viewer = camera_viewer(g, g.camera_position(3, 2));
    viewer.focal_disparity = scheme == Scheme::kNearest ? -2.25 : 1.5;
    Image fast;
    render(lf.view(), viewer, options, fast);
    CHECK(fast.pixels == lf.images[static_cast<std::size_t>(g.camera_index(3, 2))].pixels);
  }
}

TEST_CASE("a plane off the slab's focal plane is sharp when the view focuses on its depth") {
  testing::PlaneScene scene{testing::small_geometry(), 0};
  scene.g.image_width = scene.g.image_height = 48;
  scene.g.pixel_pitch_s = scene.g.pixel_pitch_t = 0.05;
  for (const double depth : {2 * scene.g.focal_distance, 0.6 * scene.g.focal_distance}) {
    scene.depth = depth;
    const testing::TestLightField lf = scene.light_field();
    // Between four cameras, where every camera's sample moves.
    const SlabGeometry& g = scene.g;
    const Vec3 eye{g.u0() + 1.5 * g.camera_spacing_u, g.v0() + 1.5 * g.camera_spacing_v, 0};
    const Image truth = scene.view_from(eye);
    for (const Scheme scheme : {Scheme::kUVBilinear, Scheme::kQuadrilinear}) {
      CAPTURE(depth);
      CAPTURE(to_string(scheme));
      RenderOptions options;
      options.scheme = scheme;
      Viewer viewer = camera_viewer(g, eye);
      Image on_slab_plane, focused;
      render(lf.view(), viewer, options, on_slab_plane);
      viewer.focal_disparity = focal_disparity_from_depth(g, depth);
      render(lf.view(), viewer, options, focused);
      // Away from the border, where moved samples fall off the images and take their edges.
      const auto inner = [](const Image& image) {
        constexpr int kMargin = 5;
        return crop(image, kMargin, kMargin, image.width - 2 * kMargin, image.height - 2 * kMargin);
      };
      const double before = compare_images(inner(on_slab_plane), inner(truth)).psnr_db;
      const double after = compare_images(inner(focused), inner(truth)).psnr_db;
      MESSAGE(to_string(scheme) << " plane at " << depth << ": " << before << " dB on the slab's "
                                << "plane, " << after << " dB focused on it");
      CHECK(after > before + 6);
      // Nearest in (s,t) rounds each moved sample to a pixel; bilinear follows it exactly.
      CHECK(after > (scheme == Scheme::kQuadrilinear ? 40 : 25));
    }
  }
}

TEST_CASE("bilinear (u,v) weights blend constant images as equation 4.2 says") {
  SlabGeometry g = testing::small_geometry();
  testing::TestLightField lf{g, {}};
  for (int c = 0; c < g.camera_count(); ++c) {
    Image image(g.image_width, g.image_height);
    const Rgb8 colour{static_cast<std::uint8_t>(40 * (c % g.cameras_u)),
                      static_cast<std::uint8_t>(60 * (c / g.cameras_u)), 7};
    for (int y = 0; y < image.height; ++y) {
      for (int x = 0; x < image.width; ++x) image.set(x, y, colour);
    }
    lf.images.push_back(image);
  }
  // An eye in the camera plane at grid position (1.25, 2.75): every ray has that (u*, v*).
  const Vec3 eye{g.u0() + 1.25 * g.camera_spacing_u, g.v0() + 2.75 * g.camera_spacing_v, 0};
  const Viewer viewer = default_viewer(g, eye, 16, 16);
  Image out;
  render(lf.view(), viewer, {}, out);
  // red = 40 * u*, green = 60 * v*: 50 and 165.
  int covered = 0;
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      const Rgb8 p = out.at(x, y);
      if (p == Rgb8{0, 0, 0}) continue;
      ++covered;
      CHECK(p == Rgb8{50, 165, 7});
    }
  }
  CHECK(covered > 100);
}

TEST_CASE("threads and a reused output buffer give the same pixels") {
  const testing::TestLightField lf = testing::noise_light_field(testing::small_geometry(), 3);
  const Viewer viewer = sample_viewers(lf.geometry, 80, 70)[1];
  RenderOptions options;
  options.scheme = Scheme::kQuadrilinear;
  Image one, three;
  render(lf.view(), viewer, options, one);
  const std::uint8_t* buffer = one.pixels.data();
  render(lf.view(), viewer, options, one);
  CHECK(one.pixels.data() == buffer);
  options.threads = 3;
  render(lf.view(), viewer, options, three);
  CHECK(one.pixels == three.pixels);
}

// Runs the renderer at another level of its vector loops until the end of the scope.
struct SimdLevelScope {
  explicit SimdLevelScope(SimdLevel level) { set_simd_level(level); }
  ~SimdLevelScope() { set_simd_level(best_simd_level()); }
};

// Light fields whose images are large enough for the vector loops' windows, and the small one.
std::vector<SlabGeometry> vector_test_geometries() {
  SlabGeometry big = testing::small_geometry();
  big.image_width = 64;
  big.image_height = 48;
  big.pixel_pitch_s = 0.04;
  big.pixel_pitch_t = 0.05;
  return {testing::small_geometry(), big};
}

struct NamedViewer {
  std::string name;
  Viewer viewer;
};

// Views chosen for the vector loops' paths: each half-group's window (magnified output), its limit
// (output just larger than the images), gathers (minified), camera boundaries inside groups (an eye
// near the slab, where a row crosses many cells), groups partly outside the slab and windows
// running past an image's end (the slab's edges and corners in view), rows that change within a
// group (tilted), and axes with a single tap (an eye on a camera).
std::vector<NamedViewer> vector_path_viewers(const SlabGeometry& g) {
  const int w = g.image_width, h = g.image_height;
  std::vector<NamedViewer> out;
  out.push_back({"magnified", default_viewer(g, {0.3, -0.2, 6}, 5 * w, 5 * h)});
  out.push_back({"just magnified", default_viewer(g, {-0.4, 0.1, 8}, w + w / 5, h + h / 5)});
  out.push_back({"minified", default_viewer(g, {0.2, 0.4, 9}, w / 3, h / 3)});
  out.push_back({"near the slab, many cells", default_viewer(g, {0.1, -0.1, 0.4}, 3 * w, 3 * h)});
  Viewer edges = default_viewer(g, {-0.7, 0.6, 5}, 3 * w, 3 * h);
  edges.fov_y_degrees *= 1.6;
  out.push_back({"slab edges in view", edges});
  for (const double sx : {-1.0, 1.0}) {
    Viewer corner = default_viewer(g, {0.2 * sx, -0.3, 4}, 2 * w, 2 * h);
    corner.look_at = {sx * (g.s0() + g.image_width * g.pixel_pitch_s), g.t0(), -g.focal_distance};
    corner.fov_y_degrees *= 0.4;
    out.push_back(
        {sx > 0 ? "the images' last pixels" : "the images' last row, first pixels", corner});
  }
  Viewer tilted = default_viewer(g, {0.5, 0.4, 5}, 4 * w, 4 * h);
  tilted.up = {0.35, 1, 0.1};
  out.push_back({"tilted", tilted});
  out.push_back({"on a camera", default_viewer(g, g.camera_position(2, 1), 3 * w, 3 * h)});
  return out;
}

// How many of a frame's pixels the widest code of the level's loops blends (the rest take
// narrower code): that the identical-pixel test below reaches both.
int vector_pixels(const testing::TestLightField& lf, const Viewer& viewer, Scheme scheme,
                  SimdLevel level) {
  const LightFieldView view = lf.view();
  const detail::Sources src = detail::sources(view);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  const detail::ChunkLoops& loops = detail::chunk_loops(scheme, level);
  Image out(viewer.width, viewer.height);
  detail::ChunkTaps t;
  int count = 0;
  for (int y = 0; y < viewer.height; ++y) {
    const detail::RowForms forms = detail::row_forms(plan, y, scheme);
    for (int x0 = 0; x0 < viewer.width; x0 += detail::kChunk) {
      count += loops.render(plan, forms, x0, std::min(detail::kChunk, viewer.width - x0), t, src,
                            {}, out.row(y) + 3 * x0);
    }
  }
  return count;
}

// Renders `viewer` at every vector level this processor has and requires the portable loop's
// pixels, with everything loaded and with only the footprint.
void require_identical_at_every_level(const testing::TestLightField& lf, const Viewer& viewer,
                                      const RenderOptions& options) {
  Image portable;
  {
    const SimdLevelScope scope(SimdLevel::kPortable);
    render(lf.view(), viewer, options, portable);
  }
  const Footprint footprint = compute_footprint(lf.geometry, viewer, options.scheme, 8);
  for (const SimdLevel level : {SimdLevel::kAvx2, SimdLevel::kAvx512}) {
    if (level > best_simd_level()) continue;
    CAPTURE(to_string(level));
    const SimdLevelScope scope(level);
    Image vector;
    render(lf.view(), viewer, options, vector);
    REQUIRE(vector.pixels == portable.pixels);
    REQUIRE(testing::render_with_only_footprint(lf, viewer, options, footprint).pixels ==
            portable.pixels);
  }
}

TEST_CASE("every vector level gives the portable loop's pixels, with all or only the footprint") {
  MESSAGE("this processor's best vector loop: " << to_string(best_simd_level()));
  std::mt19937_64 rng(5);
  const auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  for (const SlabGeometry& g : vector_test_geometries()) {
    const testing::TestLightField lf = testing::noise_light_field(g, 21);
    CAPTURE(g.image_width);
    std::vector<NamedViewer> viewers = vector_path_viewers(g);
    for (const NamedViewer& named : vector_path_viewers(g)) {  // on other focal planes (portable)
      Viewer refocused = named.viewer;
      refocused.focal_disparity = named.viewer.eye.x > 0 ? 1.75 : -0.8;
      viewers.push_back({named.name + ", refocused", refocused});
    }
    for (int n = 0; n < 200; ++n) {
      // Magnified and minified, straight and tilted, near and far.
      Viewer viewer =
          default_viewer(g, {uniform(-1.5, 1.5), uniform(-1.5, 1.5), uniform(0.2, 15)},
                         static_cast<int>(uniform(8, 140)), static_cast<int>(uniform(8, 100)));
      viewer.fov_y_degrees *= uniform(0.5, 1.6);
      if (n % 3 == 0) viewer.up = {uniform(-0.5, 0.5), 1, uniform(-0.2, 0.2)};
      viewers.push_back({"random " + std::to_string(n), viewer});
    }
    for (const NamedViewer& named : viewers) {
      for (const Scheme scheme : kPlaneSchemes) {
        CAPTURE(named.name);
        CAPTURE(to_string(scheme));
        RenderOptions options;
        options.scheme = scheme;
        options.background = {9, 8, 7};
        require_identical_at_every_level(lf, named.viewer, options);
      }
    }
  }
}

TEST_CASE("the identical-pixel views reach the vector code and the narrower code") {
  for (const SimdLevel level : {SimdLevel::kAvx2, SimdLevel::kAvx512}) {
    if (level > best_simd_level()) continue;
    for (const SlabGeometry& g : vector_test_geometries()) {
      const testing::TestLightField lf = testing::noise_light_field(g, 21);
      for (const Scheme scheme : kPlaneSchemes) {
        CAPTURE(to_string(level));
        CAPTURE(g.image_width);
        CAPTURE(to_string(scheme));
        // Covered pixels that the vector code leaves to narrower code, not only the background.
        long long vector = 0, covered = 0;
        for (const NamedViewer& named : vector_path_viewers(g)) {
          const int count = vector_pixels(lf, named.viewer, scheme, level);
          const auto in_slab = static_cast<long long>(frame_cost(g, named.viewer, scheme).covered);
          // (The AVX-512 loops leave row ends shorter than sixteen pixels to the AVX2 code.)
          if (named.name == "magnified") CHECK(count * 10 >= in_slab * 7);
          vector += count;
          covered += in_slab;
        }
        CHECK(vector * 3 > covered);
        CHECK(vector < covered);
        // Refocused, each camera its own pixels: gathered for uv-bilinear and quadrilinear
        // (nearest and st-bilinear read one camera, as on the slab's plane).
        Viewer refocused = vector_path_viewers(g)[0].viewer;
        refocused.focal_disparity = 1.25;
        CHECK(vector_pixels(lf, refocused, scheme, level) > 0);
      }
    }
  }
}

TEST_CASE("render rejects invalid input before reading any image") {
  const SlabGeometry g = testing::small_geometry();
  LightFieldView nothing{
      g, std::vector<const std::uint8_t*>(static_cast<std::size_t>(g.camera_count()), nullptr)};
  Viewer viewer = default_viewer(g, {0, 0, 5}, 8, 8);
  viewer.eye.y = std::numeric_limits<double>::quiet_NaN();
  Image out;
  CHECK_THROWS_WITH_AS(render(nothing, viewer, {}, out), "eye position is not finite", Error);
  CHECK_THROWS_WITH_AS(render_reference(nothing, viewer, {}, out), "eye position is not finite",
                       Error);
  LightFieldView short_view{g, {}};
  CHECK_THROWS_WITH_AS(render(short_view, default_viewer(g, {0, 0, 5}, 8, 8), {}, out),
                       doctest::Contains("light field has 0 images"), Error);
}

TEST_CASE("scheme names") {
  for (const Scheme s : kPlaneSchemes) CHECK(parse_scheme(to_string(s)) == s);
  CHECK(parse_scheme("b") == Scheme::kUVBilinear);
  CHECK_THROWS_WITH_AS(parse_scheme("bicubic"), doctest::Contains("unknown scheme 'bicubic'"),
                       Error);
}

}  // namespace
}  // namespace lf
