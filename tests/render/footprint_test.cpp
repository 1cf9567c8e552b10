#include "render/footprint.h"

#include <numbers>
#include <random>

#include "fixture.h"
#include "render/kernel.h"
#include "render/render.h"
#include "render/simd.h"
#include "testing/testing.h"

namespace lf {
namespace {

std::vector<Viewer> viewers(const SlabGeometry& g) {
  std::vector<Viewer> out;
  for (const Vec3 eye :
       {Vec3{0, 0, 12}, Vec3{0.9, -0.4, 3}, Vec3{-0.3, 0.2, 0.7}, Vec3{0.05, 0.1, -0.8}}) {
    out.push_back(default_viewer(g, eye, 40, 33));
  }
  return out;
}

TEST_CASE("rendering with only the footprint loaded gives identical pixels") {
  const testing::TestLightField lf = testing::noise_light_field(testing::small_geometry(), 21);
  for (const int tile_size : {4, 7, 64}) {
    for (const Scheme scheme : kPlaneSchemes) {
      for (const Viewer& viewer : viewers(lf.geometry)) {
        CAPTURE(tile_size);
        CAPTURE(to_string(scheme));
        RenderOptions options;
        options.scheme = scheme;
        const Footprint footprint = compute_footprint(lf.geometry, viewer, scheme, tile_size);
        Image full;
        render(lf.view(), viewer, options, full);
        CHECK(testing::render_with_only_footprint(lf, viewer, options, footprint).pixels ==
              full.pixels);
        if (tile_size < 8)
          CHECK(footprint.tile_count() < footprint.cameras() * footprint.grid().count());
      }
    }
  }
}

// Every (camera, tile) cell the renderer's per-pixel walk reads with non-zero weight, one pixel
// at a time: what compute_footprint must equal, whatever shortcuts it takes.
Footprint walked_footprint(const SlabGeometry& g, const Viewer& viewer, Scheme scheme,
                           int tile_size) {
  const TileGrid grid(g.image_width, g.image_height, tile_size);
  Footprint f(g.camera_count(), grid);
  detail::for_each_covered_pixel(
      detail::make_frame_plan(g, viewer), scheme, [&](const detail::PixelTaps& p) {
        for (int iv = 0; iv < p.v.count; ++iv) {
          for (int iu = 0; iu < p.u.count; ++iu) {
            const detail::AxisTaps &s = p.s[iu], &t = p.t[iv];
            for (int it = 0; it < t.count; ++it) {
              for (int is = 0; is < s.count; ++is) {
                f.add(p.v.index[iv] * g.cameras_u + p.u.index[iu],
                      (t.index[it] / tile_size) * grid.tiles_x() + s.index[is] / tile_size);
              }
            }
          }
        }
      });
  return f;
}

TEST_CASE("the footprint is every cell the per-pixel walk reads, with every instruction set") {
  const SlabGeometry g = testing::small_geometry();
  std::vector<Viewer> views = viewers(g);
  // Bigger outputs: magnified and minified views, many pixels per tile.
  for (const Vec3 eye : {Vec3{0.2, -0.1, 2}, Vec3{-0.6, 0.5, 9}}) {
    views.push_back(default_viewer(g, eye, 301, 203));
  }
  for (const SimdLevel level : {SimdLevel::kPortable, SimdLevel::kAvx2, SimdLevel::kAvx512}) {
    set_simd_level(level);
    for (const int tile_size : {3, 8, 64}) {
      for (const Scheme scheme : kPlaneSchemes) {
        for (const Viewer& viewer : views) {
          CAPTURE(to_string(simd_level()));
          CAPTURE(tile_size);
          CAPTURE(to_string(scheme));
          CAPTURE(viewer.width);
          const Footprint fast = compute_footprint(g, viewer, scheme, tile_size);
          const Footprint walked = walked_footprint(g, viewer, scheme, tile_size);
          CHECK(fast.tiles() == walked.tiles());
          Footprint walk;
          walk_footprint(g, viewer, scheme, tile_size, walk);
          CHECK(walk.tiles() == walked.tiles());
          CHECK_FALSE(fast.empty());
        }
      }
    }
  }
  set_simd_level(best_simd_level());
}

// Viewpoints of every kind the row-by-row footprint must get right: anywhere in front of the
// focal plane, near the camera plane, exactly on cameras and grid edges, grazing the planes (rows
// whose rays turn away from the slab), looking along the axis or away from the slab.
std::vector<Viewer> many_viewers(const SlabGeometry& g, int width, int height, int count,
                                 std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  std::vector<Viewer> out;
  while (static_cast<int>(out.size()) < count) {
    const int kind = static_cast<int>(out.size()) % 6;
    Viewer v;
    v.width = width;
    v.height = height;
    v.fov_y_degrees = uniform(2, 120);
    v.look_at = {uniform(g.s0() - 0.5, -g.s0() + 0.5), uniform(g.t0() - 0.5, -g.t0() + 0.5),
                 -g.focal_distance};
    switch (kind) {
      case 0:  // anywhere in front of the focal plane
        v.eye = {uniform(-2, 2), uniform(-2, 2), uniform(-2.9, 20)};
        break;
      case 1:  // near the camera plane, either side
        v.eye = {uniform(-1.5, 1.5), uniform(-1.5, 1.5), uniform(-1e-3, 1e-3)};
        break;
      case 2: {  // exactly on a camera, in its plane or above it
        v.eye = g.camera_position(static_cast<int>(uniform(0, g.cameras_u - 1e-9)),
                                  static_cast<int>(uniform(0, g.cameras_v - 1e-9)));
        if (uniform(0, 1) < 0.5) v.eye.z = uniform(0.1, 10);
        break;
      }
      case 3: {  // grazing: looking almost parallel to the planes
        const double a = uniform(0, 2 * std::numbers::pi);
        const double dz[] = {0.0, -1e-9, -1e-5, -1e-3, -0.1, 1e-9};
        v.eye = {uniform(-1, 1), uniform(-1, 1), uniform(0.01, 5)};
        v.look_at = v.eye + Vec3{std::cos(a), std::sin(a), dz[static_cast<int>(uniform(0, 6))]};
        v.up = {0, 0, 1};
        break;
      }
      case 4:  // along the axis, or away from the slab
        v.eye = {uniform(-1, 1), uniform(-1, 1), uniform(0.01, 20)};
        v.look_at = v.eye + Vec3{0, 0, uniform(0, 1) < 0.7 ? -1.0 : 1.0};
        break;
      default:  // on the grid's edges
        v.eye = {uniform(0, 1) < 0.5 ? g.u0() : -g.u0(), uniform(g.v0(), -g.v0()),
                 uniform(0, 1) < 0.5 ? 0.0 : uniform(0.01, 8)};
        break;
    }
    try {
      validate(g, v);
      out.push_back(v);
    } catch (const Error&) {
    }
  }
  return out;
}

TEST_CASE("the row-by-row footprint names exactly the per-pixel walk's cells") {
  const SlabGeometry g = testing::small_geometry();
  SlabGeometry large = g;  // images of 300 x 260 pixels: many tiles, many per output row
  large.image_width = 300;
  large.image_height = 260;
  large.pixel_pitch_s = g.pixel_pitch_s * g.image_width / large.image_width;
  large.pixel_pitch_t = g.pixel_pitch_t * g.image_height / large.image_height;
  struct Case {
    const SlabGeometry* geometry;
    int width, height, views;
  };
  long long cells = 0;
  int footprints = 0;
  for (const Case c : {Case{&g, 37, 29, 300}, Case{&g, 160, 120, 60}, Case{&large, 301, 203, 60},
                       Case{&large, 512, 512, 12}}) {
    for (const Viewer& viewer :
         many_viewers(*c.geometry, c.width, c.height, c.views, 7 + c.width)) {
      for (const int tile_size : {1, 5, 8, 64}) {
        for (const Scheme scheme : kPlaneSchemes) {
          CAPTURE(c.width);
          CAPTURE(tile_size);
          CAPTURE(to_string(scheme));
          Footprint fast, walked;
          compute_footprint(*c.geometry, viewer, scheme, tile_size, fast);
          walk_footprint(*c.geometry, viewer, scheme, tile_size, walked);
          REQUIRE(fast.tiles() == walked.tiles());
          cells += fast.tile_count();
          ++footprints;
        }
      }
    }
  }
  MESSAGE(footprints << " footprints, " << cells << " cells");
  CHECK(cells > footprints);  // the viewpoints mostly see the slab
}

TEST_CASE("the footprint holds nothing the reference weighs zero") {
  const SlabGeometry g = testing::small_geometry();
  for (const Scheme scheme : kPlaneSchemes) {
    for (const Viewer& viewer : viewers(g)) {
      const Footprint footprint = compute_footprint(g, viewer, scheme, 5);
      const Footprint bound = testing::reference_footprint_bound(g, viewer, scheme, 5);
      for (const TileId id : footprint.tiles()) {
        CAPTURE(id.camera);
        CAPTURE(id.tile);
        CHECK(bound.contains(id.camera, id.tile));
      }
    }
  }
}

TEST_CASE("an eye exactly on a camera position needs one image") {
  const SlabGeometry g = testing::small_geometry();
  for (const int j : {0, 2, g.cameras_u - 1}) {
    for (const int k : {0, g.cameras_v - 1}) {
      const Viewer viewer = default_viewer(g, g.camera_position(j, k), 30, 30);
      for (const Scheme scheme : {Scheme::kNearest, Scheme::kUVBilinear}) {
        const Footprint footprint = compute_footprint(g, viewer, scheme);
        CHECK(footprint.images() == std::vector<int>{g.camera_index(j, k)});
      }
    }
  }
}

TEST_CASE("uv-bilinear needs more images than nearest from the same viewpoint") {
  const SlabGeometry g = testing::small_geometry();
  const Viewer viewer = default_viewer(g, {0.13, 0.07, 6}, 32, 32);
  const int nearest = compute_footprint(g, viewer, Scheme::kNearest).image_count();
  const int bilinear = compute_footprint(g, viewer, Scheme::kUVBilinear).image_count();
  CHECK(nearest >= 1);
  CHECK(bilinear > nearest);
}

TEST_CASE("footprint union and listing") {
  const SlabGeometry g = testing::small_geometry();
  Footprint a(g.camera_count(), TileGrid(g.image_width, g.image_height, 8));
  Footprint b = a;
  a.add(3, 1);
  b.add(3, 2);
  b.add(7, 0);
  a.add(b);
  CHECK(a.tile_count() == 3);
  CHECK(a.images() == std::vector<int>{3, 7});
  CHECK(a.tiles() == std::vector<TileId>{{3, 1}, {3, 2}, {7, 0}});
  Footprint other(g.camera_count(), TileGrid(g.image_width, g.image_height, 4));
  CHECK_THROWS(a.add(other));
}

TEST_CASE("tile grid covers the image with smaller edge tiles") {
  const TileGrid grid(100, 70, 32);
  CHECK(grid.tiles_x() == 4);
  CHECK(grid.tiles_y() == 3);
  CHECK(grid.rect(0) == TileRect{0, 0, 32, 32});
  CHECK(grid.rect(3) == TileRect{96, 0, 4, 32});
  CHECK(grid.rect(11) == TileRect{96, 64, 4, 6});
  CHECK(grid.tile_at(99, 69) == 11);
  CHECK(grid.tile_at(31, 32) == 4);
}

TEST_CASE("a rectangle overlaps exactly the tiles any of its pixels lie in") {
  const TileGrid grid(100, 70, 32);
  CHECK(grid.tiles_overlapping({0, 0, 32, 32}) == std::vector<int>{0});
  CHECK(grid.tiles_overlapping({31, 31, 2, 2}) == std::vector<int>{0, 1, 4, 5});
  CHECK(grid.tiles_overlapping({0, 0, 100, 70}).size() == 12);
  CHECK(grid.tiles_overlapping({96, 64, 4, 6}) == std::vector<int>{11});
  CHECK(grid.tiles_overlapping({40, 10, 0, 0}).empty());
  // Against the definition, pixel by pixel, for every rectangle of a coarse set.
  for (int x = 0; x < 100; x += 9) {
    for (int y = 0; y < 70; y += 7) {
      for (const int w : {1, 5, 31, 33}) {
        for (const int h : {1, 6, 40}) {
          if (x + w > 100 || y + h > 70) continue;
          std::vector<int> expected;
          for (int t = 0; t < grid.count(); ++t) {
            const TileRect r = grid.rect(t);
            if (r.x < x + w && x < r.x + r.width && r.y < y + h && y < r.y + r.height) {
              expected.push_back(t);
            }
          }
          CHECK(grid.tiles_overlapping({x, y, w, h}) == expected);
        }
      }
    }
  }
}

}  // namespace
}  // namespace lf
