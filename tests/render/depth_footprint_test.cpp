// The depth-corrected scheme's footprint (compute_depth_footprint): exact for any maps within its
// range, holding every tile the kernel reads, and not much more.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "fixture.h"
#include "render/depth_kernel.h"
#include "render/depth_map.h"
#include "render/footprint.h"
#include "render/reference.h"
#include "render/render.h"
#include "testing/testing.h"

namespace lf {
namespace {

std::vector<Viewer> viewers(const SlabGeometry& g) {
  std::vector<Viewer> out;
  for (const Vec3 eye : {Vec3{0, 0, 12}, Vec3{0.9, -0.4, 3}, Vec3{-0.3, 0.2, 0.7},
                         Vec3{1.6, 1.2, 5}, Vec3{0.05, 0.1, -0.8}}) {
    out.push_back(default_viewer(g, eye, 40, 33));
  }
  out[1].focal_disparity = 1.5;  // ignored by the scheme, allowed
  return out;
}

DisparityRange range_of(const DecodedLightField& lf) {
  DisparityRange range{std::numeric_limits<double>::infinity(),
                       -std::numeric_limits<double>::infinity()};
  for (const std::vector<float>& map : lf.disparities) {
    const auto [low, high] = std::minmax_element(map.begin(), map.end());
    range.low = std::min(range.low, static_cast<double>(*low));
    range.high = std::max(range.high, static_cast<double>(*high));
  }
  return range;
}

// Noise images and maps of random values in `range`, each map holding both of its ends.
DecodedLightField noise_depth(const SlabGeometry& g, DisparityRange range, std::uint64_t seed) {
  const testing::TestLightField images = testing::noise_light_field(g, seed);
  DecodedLightField lf{g, images.images, {}};
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> value(range.low, range.high);
  for (int c = 0; c < g.camera_count(); ++c) {
    std::vector<float> map(static_cast<std::size_t>(g.image_width) * g.image_height);
    for (float& d : map) d = static_cast<float>(value(random));
    map[random() % map.size()] = static_cast<float>(range.low);
    map[random() % map.size()] = static_cast<float>(range.high);
    lf.disparities.push_back(std::move(map));
  }
  return lf;
}

// Depth-corrected pixels from only the footprint's tiles (the others poison) against the whole
// render.
void check_exact(const DecodedLightField& lf, DisparityRange range, int tile_size) {
  const testing::TiledCopy tiles = testing::cut_into_tiles(lf, tile_size);
  const RenderOptions options{Scheme::kDepthCorrected, {3, 2, 1}, 1};
  Footprint footprint;
  for (const Viewer& viewer : viewers(lf.geometry)) {
    compute_depth_footprint(lf.geometry, viewer, range, tile_size, footprint);
    Image whole, tiled;
    render(lf.view(), viewer, options, whole);
    render(tiles.view(&footprint), viewer, options, tiled);
    CHECK(tiled.pixels == whole.pixels);
  }
}

TEST_CASE("depth footprint: rendering with only its tiles loaded gives identical pixels") {
  const testing::LayeredScene scene;
  const DecodedLightField layered = scene.light_field();
  const DisparityRange range = range_of(layered);
  for (const int tile_size : {3, 5, 8, 64}) {
    CAPTURE(tile_size);
    check_exact(layered, range, tile_size);
    check_exact(layered, {range.low - 0.5, range.high + 2}, tile_size);
    for (const DisparityRange noise : {DisparityRange{-1.5, 2.5}, DisparityRange{0.7, 0.7},
                                       DisparityRange{-6, -2}, DisparityRange{-40, 40}}) {
      CAPTURE(noise.low);
      CAPTURE(noise.high);
      check_exact(noise_depth(layered.geometry, noise, 9), noise, tile_size);
    }
  }
}

// The depth kernel over whole images and maps, noting every tile it reads.
struct Recording {
  detail::Sources images;
  detail::DepthSources maps;
  int cameras_u;
  float shear_ratio;
  TileGrid grid;
  Footprint* read;
};

const std::uint8_t* camera_pixel(const Recording& r, int j, int k, int x, int y) {
  r.read->add(k * r.cameras_u + j, r.grid.tile_at(x, y));
  return detail::camera_pixel(r.images, j, k, x, y);
}

struct RecordingMap {
  const Recording* recording;
  int camera;
};

RecordingMap camera_map(const Recording& r, int camera) {
  return {&r, camera};
}

float map_value(const RecordingMap& m, int x, int y) {
  m.recording->read->add(m.camera, m.recording->grid.tile_at(x, y));
  return detail::map_value(detail::camera_map(m.recording->maps, m.camera), x, y);
}

Footprint tiles_read(const DecodedLightField& lf, const Viewer& viewer, int tile_size) {
  const SlabGeometry& g = lf.geometry;
  const LightFieldView view = lf.view();
  const TileGrid grid(g.image_width, g.image_height, tile_size);
  Footprint read(g.camera_count(), grid);
  const auto ratio = static_cast<float>(row_disparity_ratio(g));
  const Recording recording{detail::sources(view),
                            {view.disparities.data(), g.image_width, ratio},
                            g.cameras_u,
                            ratio,
                            grid,
                            &read};
  const detail::FramePlan plan = detail::make_frame_plan(g, viewer);
  detail::DepthChunk chunk;
  std::vector<std::uint8_t> row(3 * static_cast<std::size_t>(viewer.width));
  for (int y = 0; y < viewer.height; ++y) {
    const detail::RowForms forms = detail::row_forms(plan, y, Scheme::kDepthCorrected);
    for (int x0 = 0; x0 < plan.width; x0 += detail::kChunk) {
      detail::render_depth_chunk(plan, forms, x0, std::min(detail::kChunk, plan.width - x0), chunk,
                                 recording, recording, {0, 0, 0}, row.data() + 3 * x0);
    }
  }
  return read;
}

// How many of inner's tiles outer lacks.
int outside(const Footprint& outer, const Footprint& inner) {
  int count = 0;
  for (const TileId id : inner.tiles()) count += !outer.contains(id.camera, id.tile);
  return count;
}

bool contains(const Footprint& outer, const Footprint& inner) {
  return outside(outer, inner) == 0;
}

TEST_CASE("depth footprint: every tile the kernel reads, and for one disparity no more") {
  const testing::LayeredScene scene;
  const DecodedLightField layered = scene.light_field();
  const SlabGeometry& g = layered.geometry;
  int plane_tiles = 0, named_tiles = 0;
  for (const int tile_size : {4, 8}) {
    for (const Viewer& viewer : viewers(g)) {
      Footprint footprint;
      const DisparityRange range = range_of(layered);
      compute_depth_footprint(g, viewer, range, tile_size, footprint);
      CHECK(contains(footprint, tiles_read(layered, viewer, tile_size)));
      const DisparityRange noise_range{-1.5, 2.5};
      compute_depth_footprint(g, viewer, noise_range, tile_size, footprint);
      CHECK(contains(footprint, tiles_read(noise_depth(g, noise_range, 4), viewer, tile_size)));
      // One plane: the kernel reads exactly the footprint, which holds the plane footprint of
      // quadrilinear focused on it and lies within that and the slab plane's, all but.
      for (const float d : {0.0f, 1.25f, -2.0f}) {
        CAPTURE(d);
        DecodedLightField plane = layered;
        for (std::vector<float>& map : plane.disparities) std::fill(map.begin(), map.end(), d);
        compute_depth_footprint(g, viewer, {d, d}, tile_size, footprint);
        CHECK(footprint.tiles() == tiles_read(plane, viewer, tile_size).tiles());
        Viewer focused = viewer;
        focused.focal_disparity = d;
        Footprint planes = compute_footprint(g, focused, Scheme::kQuadrilinear, tile_size);
        CHECK(contains(footprint, planes));
        focused.focal_disparity = 0;
        planes.add(compute_footprint(g, focused, Scheme::kQuadrilinear, tile_size));
        // Beyond them only where a sample lies exactly on a pixel: the kernel reads the 2 x 2
        // pixels whatever their weights, the plane schemes one pixel of weight 1.
        CHECK(outside(planes, footprint) <= 2);
        plane_tiles += planes.tile_count();
        named_tiles += footprint.tile_count();
      }
    }
  }
  MESSAGE("one plane: the depth footprints name "
          << named_tiles << " tiles, the two plane footprints " << plane_tiles);
}

TEST_CASE("depth footprint: an eye on a camera needs that camera's image and map alone") {
  const testing::LayeredScene scene;
  const DecodedLightField lf = scene.light_field();
  const SlabGeometry& g = lf.geometry;
  const DisparityRange range = range_of(lf);
  const RenderOptions options{Scheme::kDepthCorrected, {0, 0, 0}, 1};
  for (const int j : {0, 2, g.cameras_u - 1}) {
    for (const int k : {0, g.cameras_v - 1}) {
      CAPTURE(j);
      CAPTURE(k);
      const Viewer viewer = default_viewer(g, g.camera_position(j, k), 30, 30);
      Footprint footprint;
      compute_depth_footprint(g, viewer, range, 8, footprint);
      CHECK(footprint.images() == std::vector<int>{g.camera_index(j, k)});
      // The cameras of weight 0 neither propose nor are read: absent, the frame is the same.
      LightFieldView alone = lf.view();
      for (int c = 0; c < g.camera_count(); ++c) {
        if (c == g.camera_index(j, k)) continue;
        alone.images[static_cast<std::size_t>(c)] = nullptr;
        alone.disparities[static_cast<std::size_t>(c)] = nullptr;
      }
      Image whole, fast, reference, reference_alone;
      render(lf.view(), viewer, options, whole);
      render(alone, viewer, options, fast);
      CHECK(fast.pixels == whole.pixels);
      render_reference(lf.view(), viewer, options, reference);
      render_reference(alone, viewer, options, reference_alone);
      CHECK(reference_alone.pixels == reference.pixels);
    }
  }
}

TEST_CASE("depth footprint: an invalid range says so") {
  const SlabGeometry g = testing::small_geometry();
  const Viewer viewer = default_viewer(g, {0.1, 0.2, 6}, 16, 16);
  Footprint footprint;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const DisparityRange range : {DisparityRange{nan, 1}, DisparityRange{0, nan},
                                     DisparityRange{2, 1}, DisparityRange{-inf, 0}}) {
    CHECK_THROWS_WITH_AS(compute_depth_footprint(g, viewer, range, 8, footprint),
                         doctest::Contains("is not a finite range with low <= high"), Error);
  }
  CHECK_THROWS_AS(compute_depth_footprint(g, viewer, {0, 1}, 0, footprint), Error);
}

}  // namespace
}  // namespace lf
