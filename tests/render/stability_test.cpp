// Numerical stability: the fast path, the reference and the footprint over 100,000 random and
// adversarial viewpoints: eyes 1e-7 from either plane and 1e6 away, grazing rays, eyes exactly
// on camera positions, grid edges and corners, look-at straight along and away from the axis.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "common/error.h"
#include "fixture.h"
#include "render/depth_map.h"
#include "render/footprint.h"
#include "render/kernel.h"
#include "render/loops.h"
#include "render/reference.h"
#include "render/render.h"
#include "render/simd.h"
#include "testing/testing.h"

namespace lf {
namespace {

constexpr int kViewpoints = 100'000;
constexpr int kTileSize = 8;

class ViewpointGenerator {
 public:
  ViewpointGenerator(const SlabGeometry& g, std::uint64_t seed) : g_(g), rng_(seed) {}

  // Viewpoint `i`, of the kind i % 10, every other one on a moved focal plane.
  Viewer next(int i) {
    for (int attempt = 0;; ++attempt) {
      Viewer v = make(i % 10);
      if (i % 2 == 1) v.focal_disparity = focal_disparity(v);
      try {
        validate(g_, v);
        return v;
      } catch (const Error&) {
        REQUIRE(attempt < 1000);
      }
    }
  }

  std::string kind_name(int kind) const {
    static const char* names[] = {"random",         "random",        "random",  "random",
                                  "near a plane",   "far away",      "grazing", "on a camera",
                                  "on a grid edge", "along the axis"};
    return names[kind];
  }

 private:
  double uniform(double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng_);
  }
  int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  Vec3 unit() {
    const double z = uniform(-1, 1), a = uniform(0, 2 * std::numbers::pi), r = std::sqrt(1 - z * z);
    return {r * std::cos(a), r * std::sin(a), z};
  }
  Vec3 focal_target(double margin) {
    return {uniform(g_.s0() - margin, -g_.s0() + margin),
            uniform(g_.t0() - margin, -g_.t0() + margin), -g_.focal_distance};
  }

  // A focal plane: anywhere by disparity, near and far depths, behind the camera plane (negative
  // depths), behind an eye between the planes, and disparities of many images' widths.
  double focal_disparity(const Viewer& v) {
    const double d = g_.focal_distance;
    switch (integer(0, 5)) {
      case 0:
        return uniform(-4, 4);
      case 1:
        return focal_disparity_from_depth(g_, d * std::exp(uniform(std::log(0.2), std::log(20.0))));
      case 2:
        return focal_disparity_from_depth(g_, -uniform(0.1, 10) * d);
      case 3:
        return focal_disparity_from_depth(
            g_, v.eye.z < 0 ? uniform(0.01, 1) * -v.eye.z : uniform(0.01, 1) * d);
      case 4:
        return uniform(-1, 1) * 3 * g_.image_width;
      default:
        return focal_disparity_from_depth(g_, std::numeric_limits<double>::infinity());
    }
  }

  Viewer make(int kind) {
    const double d = g_.focal_distance;
    Viewer v;
    v.width = integer(1, 9);
    v.height = integer(1, 9);
    v.up = uniform(0, 1) < 0.5 ? Vec3{0, 1, 0} : unit();
    v.fov_y_degrees = uniform(0.5, 150);
    v.look_at = focal_target(0.5);
    switch (kind) {
      case 4: {  // 1e-7 from the camera plane (either side) or the focal plane
        const double z[] = {1e-7, -1e-7, -d + 1e-7};
        v.eye = {uniform(g_.u0(), -g_.u0()), uniform(g_.v0(), -g_.v0()), z[integer(0, 2)]};
        break;
      }
      case 5: {  // 10^6 away
        const double r = uniform(1e5, 1e6);
        const Vec3 dir = normalize(Vec3{uniform(-1, 1), uniform(-1, 1), uniform(0.2, 1)});
        v.eye = dir * r;
        v.look_at = {0, 0, -d};
        v.fov_y_degrees = uniform(0.5, 2) * fitting_fov_degrees(g_, v.eye);
        break;
      }
      case 6: {  // grazing: looking almost parallel to the planes
        const double a = uniform(0, 2 * std::numbers::pi);
        const double dz[] = {0.0, -1e-9, -1e-5, -1e-3, 1e-9};
        v.eye = {uniform(-1, 1), uniform(-1, 1), uniform(0.01, 5)};
        v.look_at = v.eye + Vec3{std::cos(a), std::sin(a), dz[integer(0, 4)]};
        v.up = {0, 0, 1};
        v.fov_y_degrees = uniform(0.5, 120);
        break;
      }
      case 7: {  // exactly on a camera position, in the plane or above it
        const int j = integer(0, g_.cameras_u - 1), k = integer(0, g_.cameras_v - 1);
        v.eye = g_.camera_position(j, k);
        if (uniform(0, 1) < 0.5) v.eye.z = uniform(0.1, 10);
        break;
      }
      case 8: {  // on the grid's edges and corners: u* exactly on the first or last camera
        const double xs[] = {g_.u0(), -g_.u0(), uniform(g_.u0(), -g_.u0())};
        const double ys[] = {g_.v0(), -g_.v0(), uniform(g_.v0(), -g_.v0())};
        v.eye = {xs[integer(0, 2)], ys[integer(0, 2)],
                 uniform(0, 1) < 0.5 ? 0.0 : uniform(0.01, 8)};
        break;
      }
      case 9: {  // looking straight along the axis, or straight away from it
        v.eye = {uniform(-1, 1), uniform(-1, 1), uniform(0.01, 20)};
        v.look_at = v.eye + Vec3{0, 0, uniform(0, 1) < 0.7 ? -1.0 : 1.0};
        v.up = {0, 1, 0};
        break;
      }
      default: {  // anywhere in front of the focal plane, at distances over five decades
        v.eye = {uniform(-2, 2), uniform(-2, 2),
                 -d + std::exp(uniform(std::log(1e-3), std::log(50.0)))};
        if (uniform(0, 1) < 0.5)
          v.fov_y_degrees = std::min(170.0, fitting_fov_degrees(g_, v.eye) * uniform(0.3, 3));
        break;
      }
    }
    return v;
  }

  SlabGeometry g_;
  std::mt19937_64 rng_;
};

TEST_CASE("100,000 random and adversarial viewpoints") {
  const testing::TestLightField lf = testing::noise_light_field(testing::small_geometry(), 99);
  const SlabGeometry& g = lf.geometry;
  ViewpointGenerator generator(g, 2024);
  long long pixels = 0, covered = 0, ambiguous = 0, mismatched = 0, bad_weights = 0,
            footprint_errors = 0, interior = 0, interior_errors = 0;
  long long covered_by_kind[10] = {}, ambiguous_by_kind[10] = {};
  std::string first_problem;
  const auto problem = [&](const std::string& what) {
    if (first_problem.empty()) first_problem = what;
  };

  for (int i = 0; i < kViewpoints; ++i) {
    const Viewer viewer = generator.next(i);
    RenderOptions options;
    options.scheme = kPlaneSchemes[static_cast<std::size_t>(i / 10 % 4)];
    options.background = {1, 2, 3};
    const std::string where =
        "viewpoint " + std::to_string(i) + " (" + generator.kind_name(i % 10) + ", " +
        to_string(options.scheme) + ", focal disparity " + std::to_string(viewer.focal_disparity) +
        ", eye " + std::to_string(viewer.eye.x) + "," + std::to_string(viewer.eye.y) + "," +
        std::to_string(viewer.eye.z) + ")";

    // The reference's weights: finite, in [0, 1], summing to 1.
    const ViewerRays rays(viewer);
    for (int y = 0; y < viewer.height; ++y) {
      for (int x = 0; x < viewer.width; ++x) {
        SlabHit hit;
        if (!intersect_slab(g, rays(x, y), hit)) continue;
        const ReferenceSamples s = reference_samples(g, options.scheme, hit);
        double sum = 0;
        for (int n = 0; n < s.count; ++n) {
          const double w = s.samples[static_cast<std::size_t>(n)].weight;
          if (!std::isfinite(w) || w < 0 || w > 1) {
            ++bad_weights;
            problem(where + ": reference weight " + std::to_string(w));
          }
          sum += w;
        }
        if (std::abs(sum - 1) > 1e-6) {
          ++bad_weights;
          problem(where + ": reference weights sum to " + std::to_string(sum));
        }
      }
    }

    // The fast path's taps: finite, in [0, 1], indices in range, products summing to 1.
    const detail::FramePlan plan = detail::make_frame_plan(g, viewer);
    detail::dispatch_scheme(options.scheme, [&]<Scheme S>() {
      for (int y = 0; y < viewer.height; ++y) {
        detail::for_each_pixel_in_row<S>(
            plan, y, [](int) {},
            [&](int, const detail::PixelTaps& p) {
              const int sizes[6] = {g.cameras_u,   g.cameras_v,    g.image_width,
                                    g.image_width, g.image_height, g.image_height};
              const detail::AxisTaps* axes[6] = {&p.u, &p.v, &p.s[0], &p.s[1], &p.t[0], &p.t[1]};
              // Each camera's (s,t) weights sum to one, so the product over the six does.
              double product = 1;
              for (int a = 0; a < 6; ++a) {
                double sum = 0;
                for (int n = 0; n < axes[a]->count; ++n) {
                  const float w = axes[a]->weight[n];
                  const int index = axes[a]->index[n];
                  if (!std::isfinite(w) || w <= 0 || w > 1 || index < 0 || index >= sizes[a]) {
                    ++bad_weights;
                    problem(where + ": fast tap weight " + std::to_string(w) + " index " +
                            std::to_string(index));
                  }
                  sum += w;
                }
                product *= sum;
              }
              if (std::abs(product - 1) > 1e-6) {
                ++bad_weights;
                problem(where + ": fast weights sum to " + std::to_string(product));
              }
            });
      }
    });

    // The interior pixels' taps (row_forms' spans, no tests or clamps) are the tested loop's, at
    // every level this processor has.
    for (const SimdLevel level : kAllSimdLevels) {
      if (level > best_simd_level()) continue;
      detail::dispatch_scheme(options.scheme, [&]<Scheme S>() {
        const detail::ChunkTapsFunction taps = detail::chunk_loops(S, level).taps;
        detail::ChunkTaps fast_taps, tested_taps;
        for (int y = 0; y < viewer.height; ++y) {
          const detail::RowForms forms = detail::row_forms(plan, y, S);
          detail::RowForms tested = forms;
          for (int a = 0; a < 4; ++a) tested.interior_begin[a] = tested.interior_end[a] = 0;
          int begin = 0, end = viewer.width;
          for (int a = 0; a < 4; ++a) {
            begin = std::max(begin, forms.interior_begin[a]);
            end = std::min(end, forms.interior_end[a]);
          }
          if (level == SimdLevel::kPortable && begin < end) interior += end - begin;
          for (int x0 = 0; x0 < viewer.width; x0 += detail::kChunk) {
            const int n = std::min(detail::kChunk, viewer.width - x0);
            taps(plan, forms, x0, n, fast_taps);
            taps(plan, tested, x0, n, tested_taps);
            const auto arrays_of = [](const detail::ChunkTaps& t) {
              return std::array<const int*, 19>{t.inside, t.u0,  t.v0,  t.s0,  t.t0, t.u1, t.wu,
                                                t.v1,     t.wv,  t.s1,  t.ws,  t.t1, t.wt, t.sb0,
                                                t.tb0,    t.sb1, t.wsb, t.tb1, t.wtb};
            };
            const std::array<const int*, 19> arrays[2] = {arrays_of(fast_taps),
                                                          arrays_of(tested_taps)};
            // Nearest axes write only their first index; the second camera column's and row's
            // image taps exist in refocused plans on linear (u,v) axes.
            const int count = 5 + (bilinear_in_uv(S) ? 4 : 0);
            const bool own = plan.refocused && bilinear_in_uv(S);
            for (int k = 0; k < 19; ++k) {
              if (k >= 13) {
                if (!own || (k >= 15 && !bilinear_in_st(S))) continue;
              } else if (k >= count && !(bilinear_in_st(S) && k >= 9)) {
                continue;
              }
              if (!std::equal(arrays[0][k], arrays[0][k] + n, arrays[1][k])) {
                ++interior_errors;
                problem(where + ": interior taps differ in row " + std::to_string(y) + " at " +
                        to_string(level));
              }
            }
          }
        }
      });
    }

    // Fast against reference, and the footprint's exactness.
    Image fast;
    render(lf.view(), viewer, options, fast);
    const testing::Agreement a = testing::compare_with_reference(lf.view(), viewer, options, fast);
    pixels += a.pixels;
    covered += a.covered;
    ambiguous += a.ambiguous;
    covered_by_kind[i % 10] += a.covered;
    ambiguous_by_kind[i % 10] += a.ambiguous;
    mismatched += a.mismatched;
    if (a.mismatched > 0) problem(where + ": " + a.first_mismatch);
    const Footprint footprint = compute_footprint(g, viewer, options.scheme, kTileSize);
    if (testing::render_with_only_footprint(lf, viewer, options, footprint).pixels != fast.pixels) {
      ++footprint_errors;
      problem(where + ": rendering with only the footprint differs");
    }
    Footprint walked;
    walk_footprint(g, viewer, options.scheme, kTileSize, walked);
    if (footprint.tiles() != walked.tiles()) {
      ++footprint_errors;
      problem(where + ": the footprint differs from the per-pixel walk's");
    }
  }

  MESSAGE("pixels " << pixels << ", covered " << covered << ", ambiguous " << ambiguous);
  for (int kind = 0; kind < 10; ++kind) {
    MESSAGE(generator.kind_name(kind)
            << ": covered " << covered_by_kind[kind] << ", ambiguous " << ambiguous_by_kind[kind]);
  }
  CHECK_MESSAGE(bad_weights == 0, first_problem);
  CHECK_MESSAGE(mismatched == 0, first_problem);
  CHECK_MESSAGE(footprint_errors == 0, first_problem);
  CHECK_MESSAGE(interior_errors == 0, first_problem);
  MESSAGE("interior pixels " << interior);
  CHECK(interior > covered / 4);     // the interior loop is exercised
  CHECK(covered > pixels / 20);      // the generator really exercises the slab
  CHECK(ambiguous * 200 < covered);  // decisions on a knife edge stay rare
}

TEST_CASE("100,000 viewpoints of the depth-corrected scheme over blocks of random depth") {
  // Noise images, so that any sample taken elsewhere shows; disparity maps of 8 x 8 pixel blocks,
  // each camera's own, of any disparity within +-3 pixels per camera step or the background's,
  // so that proposals disagree, cameras are left out and edges in depth are everywhere.
  const testing::TestLightField images = testing::noise_light_field(testing::small_geometry(), 7);
  const SlabGeometry& g = images.geometry;
  DecodedLightField lf{g, images.images, {}};
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> depth_of(0.6, 14.0);
  for (int c = 0; c < g.camera_count(); ++c) {
    std::vector<float> depth(static_cast<std::size_t>(g.image_width) * g.image_height);
    std::vector<float> blocks(64);
    for (float& b : blocks) {
      b = rng() % 8 == 0 ? std::numeric_limits<float>::infinity()
                         : static_cast<float>(depth_of(rng));
    }
    for (int y = 0; y < g.image_height; ++y) {
      for (int x = 0; x < g.image_width; ++x)
        depth[static_cast<std::size_t>(y) * g.image_width + x] = blocks[(y / 8) * 8 + x / 8];
    }
    lf.disparities.push_back(disparity_map_from_depth(g, depth));
  }
  const LightFieldView view = lf.view();
  ViewpointGenerator generator(g, 77);
  const RenderOptions options{Scheme::kDepthCorrected, {1, 2, 3}, 1};
  long long covered = 0, uniform = 0, mismatched = 0, bad_weights = 0;
  std::string first_problem;
  for (int i = 0; i < kViewpoints; ++i) {
    const Viewer viewer = generator.next(i);
    Image fast, reference;
    render(view, viewer, options, fast);
    render_reference(view, viewer, options, reference);
    const ViewerRays rays(viewer);
    for (int y = 0; y < viewer.height; ++y) {
      for (int x = 0; x < viewer.width; ++x) {
        const int difference = testing::channel_difference(fast.at(x, y), reference.at(x, y));
        SlabHit hit;
        if (!intersect_slab(g, rays(x, y), hit)) continue;
        ++covered;
        double surface = 0;
        const ReferenceSamples s = reference_depth_samples(view, hit, &surface);
        double sum = 0;
        for (int n = 0; n < s.count; ++n) sum += s.samples[static_cast<std::size_t>(n)].weight;
        if (!std::isfinite(surface) || std::abs(sum - 1) > 1e-6) ++bad_weights;
        if (!testing::depth_lookups_uniform(view, hit, surface)) continue;
        ++uniform;
        if (difference > 1) {
          ++mismatched;
          if (first_problem.empty()) {
            first_problem = "viewpoint " + std::to_string(i) + " pixel (" + std::to_string(x) +
                            ", " + std::to_string(y) + ") differs by " + std::to_string(difference);
          }
        }
      }
    }
  }
  MESSAGE(covered << " covered pixels, " << uniform << " of them away from edges in depth");
  CHECK_MESSAGE(mismatched == 0, first_problem);
  CHECK(bad_weights == 0);
  CHECK(uniform > covered / 8);  // 17.5% measured
}

TEST_CASE("non-finite and out-of-range parameters are rejected before rendering") {
  const SlabGeometry g = testing::small_geometry();
  const LightFieldView nothing{
      g, std::vector<const std::uint8_t*>(static_cast<std::size_t>(g.camera_count()), nullptr)};
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity(), 1e300};
  for (const double value : bad) {
    for (int field = 0; field < 11; ++field) {
      Viewer v = default_viewer(g, {0, 0, 5}, 4, 4);
      double* targets[] = {&v.eye.x,     &v.eye.y,         &v.eye.z,          &v.look_at.x,
                           &v.look_at.y, &v.look_at.z,     &v.up.x,           &v.up.y,
                           &v.up.z,      &v.fov_y_degrees, &v.focal_disparity};
      *targets[field] = value;
      CAPTURE(field);
      CAPTURE(value);
      Image out;
      CHECK_THROWS_AS(render(nothing, v, {}, out), Error);
      CHECK_THROWS_AS(compute_footprint(g, v, Scheme::kUVBilinear), Error);
    }
  }
}

TEST_CASE("focal depths convert to disparities and back; the camera plane and NaN have none") {
  const SlabGeometry g = testing::small_geometry();
  CHECK(focal_disparity_from_depth(g, g.focal_distance) == 0);
  const double parallel = g.camera_spacing_u / g.pixel_pitch_s;
  CHECK(focal_disparity_from_depth(g, std::numeric_limits<double>::infinity()) ==
        doctest::Approx(parallel));
  CHECK(std::isinf(focal_depth_from_disparity(g, parallel)));
  for (const double depth : {0.5, 2.0, 7.0, 1e6, -3.0}) {
    CAPTURE(depth);
    CHECK(focal_depth_from_disparity(g, focal_disparity_from_depth(g, depth)) ==
          doctest::Approx(depth).epsilon(1e-9));
  }
  CHECK(focal_disparity_from_depth(g, 2 * g.focal_distance) > 0);  // farther: positive
  CHECK(focal_disparity_from_depth(g, 0.5 * g.focal_distance) < 0);
  CHECK(focal_disparity_from_depth(g, -1.0) > parallel);  // behind the camera plane
  CHECK_THROWS_WITH_AS(focal_disparity_from_depth(g, 0.0), doctest::Contains("camera plane"),
                       Error);
  CHECK_THROWS_AS(focal_disparity_from_depth(g, std::nan("")), Error);
  Viewer v = default_viewer(g, {0, 0, 5}, 4, 4);
  v.focal_disparity = 2 * kMaxFocalDisparity;
  CHECK_THROWS_WITH_AS(validate(g, v), doctest::Contains("focal disparity"), Error);
}

TEST_CASE("an eye just in front of the focal plane has a usable default field of view") {
  const SlabGeometry g = testing::small_geometry();
  const Viewer v = default_viewer(g, {0.1, 0.1, -g.focal_distance + 1e-6}, 8, 8);
  CHECK(v.fov_y_degrees <= kMaxFieldOfView);
  CHECK_NOTHROW(validate(g, v));
  Viewer behind = v;
  behind.eye.z = -g.focal_distance - 1;
  CHECK_THROWS_WITH_AS(validate(g, behind), doctest::Contains("eye at (0.1"), Error);
}

}  // namespace
}  // namespace lf
