#include "fixture.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "render/depth_map.h"
#include "render/reference.h"
#include "testing/testing.h"

namespace lf::testing {

LightFieldView TestLightField::view() const {
  LightFieldView v{geometry, {}};
  for (const Image& image : images) v.images.push_back(image.pixels.data());
  return v;
}

SlabGeometry small_geometry() {
  SlabGeometry g;
  g.cameras_u = 5;
  g.cameras_v = 4;
  g.camera_spacing_u = 0.5;
  g.camera_spacing_v = 0.6;
  g.focal_distance = 3.0;
  g.image_width = 24;
  g.image_height = 20;
  g.pixel_pitch_s = 0.1;
  g.pixel_pitch_t = 0.12;
  return g;
}

TestLightField noise_light_field(const SlabGeometry& g, std::uint64_t seed) {
  TestLightField lf{g, {}};
  for (int c = 0; c < g.camera_count(); ++c) {
    lf.images.push_back(
        noise_image(g.image_width, g.image_height, seed * 1000 + static_cast<std::uint64_t>(c)));
  }
  return lf;
}

Rgb8 PlaneScene::texture(double x, double y) const {
  const auto level = [](double v) { return static_cast<std::uint8_t>(128 + 100 * v); };
  return {level(std::sin(4 * x) * std::cos(3 * y)), level(std::cos(5 * x + 2 * y)),
          level(std::sin(3 * y - 2 * x))};
}

Rgb8 PlaneScene::seen(Vec3 from, int x, int y) const {
  const Vec3 q = g.focal_point(x, y);
  const Vec3 p = from + (q - from) * (depth / g.focal_distance);
  return texture(p.x, p.y);
}

Image PlaneScene::view_from(Vec3 from) const {
  Image out(g.image_width, g.image_height);
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) out.set(x, y, seen(from, x, y));
  }
  return out;
}

TestLightField PlaneScene::light_field() const {
  TestLightField lf{g, {}};
  for (int k = 0; k < g.cameras_v; ++k) {
    for (int j = 0; j < g.cameras_u; ++j) lf.images.push_back(view_from(g.camera_position(j, k)));
  }
  return lf;
}

namespace {

struct AxisInfo {
  double value;
  int size;         // number of grid points / pixels
  bool nearest;     // nearest-neighbour along this axis
  bool pixel_axis;  // focal-plane axis (coverage edges at -1/2 and n-1/2) or camera axis (0, n-1)
};

double& coordinate(SlabHit& hit, int axis) {
  return axis == 0 ? hit.grid_u : axis == 1 ? hit.grid_v : axis == 2 ? hit.pixel_x : hit.pixel_y;
}

bool covered(const SlabGeometry& g, const SlabHit& h) {
  return h.grid_u >= 0 && h.grid_u <= g.cameras_u - 1 && h.grid_v >= 0 &&
         h.grid_v <= g.cameras_v - 1 && h.pixel_x >= -0.5 && h.pixel_x <= g.image_width - 0.5 &&
         h.pixel_y >= -0.5 && h.pixel_y <= g.image_height - 0.5;
}

// The axes whose coordinate is within the margin of one of the scheme's discontinuities. On a
// refocused view an image axis's coordinate differs per camera (reference.h): each camera column or
// row the pixel may read is checked.
std::vector<int> ambiguous_axes(const SlabGeometry& g, Scheme scheme, const SlabHit& hit,
                                FocalShear shear) {
  std::vector<int> axes;
  SlabHit h = hit;
  const int sizes[4] = {g.cameras_u, g.cameras_v, g.image_width, g.image_height};
  for (int a = 0; a < 4; ++a) {
    const bool pixel_axis = a >= 2;
    const bool nearest = pixel_axis ? !bilinear_in_st(scheme) : !bilinear_in_uv(scheme);
    const double lo = pixel_axis ? -0.5 : 0.0, hi = pixel_axis ? sizes[a] - 0.5 : sizes[a] - 1.0;
    const double c = coordinate(h, a);
    bool near_edge = std::abs(c - lo) < kDecisionMargin || std::abs(c - hi) < kDecisionMargin;
    // The cameras along the matching camera axis whose samples the pixel may take.
    const double camera = a == 2 ? hit.grid_u : hit.grid_v;
    const double step = a == 2 ? shear.x : a == 3 ? shear.y : 0.0;
    for (const double j : {std::floor(camera), std::floor(camera) + 1, std::floor(camera + 0.5)}) {
      const double cj = pixel_axis ? c + (j - camera) * step : c;
      if (nearest && cj > lo - 1 && cj < hi + 1) {
        const double half = cj - std::floor(cj);  // distance to the x.5 boundaries
        near_edge = near_edge || std::abs(half - 0.5) < kDecisionMargin;
      }
    }
    if (near_edge) axes.push_back(a);
  }
  return axes;
}

// Calls f(hit, inside) for the hit itself and, on ambiguous axes, every combination of nudges
// to either side of the decision.
template <class F>
void for_each_candidate(const SlabGeometry& g, Scheme scheme, const SlabHit& hit, FocalShear shear,
                        bool direction_ok, F&& f) {
  const std::vector<int> axes = ambiguous_axes(g, scheme, hit, shear);
  f(hit, direction_ok && covered(g, hit));
  const int combos = 1 << axes.size();
  for (int mask = 0; mask < combos && !axes.empty(); ++mask) {
    SlabHit h = hit;
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const double sign = ((mask >> i) & 1) ? 1.0 : -1.0;
      coordinate(h, axes[i]) += sign * 2 * kDecisionMargin;
    }
    f(h, direction_ok && covered(g, h));
  }
}

// The reference value with each camera column's and row's image coordinate nudged on its own, by
// -1, 0 or +1 times twice the margin as the base-3 digits of `nudges` say (columns u0, u1, rows
// v0, v1): on a refocused view each camera's sample is its own decision, and near a half-way point
// the fast path may take either side for each.
Rgb8 nudged_reference(const LightFieldView& lf, Scheme scheme, const SlabHit& hit, FocalShear shear,
                      int nudges) {
  const SlabGeometry& g = lf.geometry;
  const ReferenceSamples base = reference_samples(g, scheme, hit, shear);
  int first_j = g.cameras_u, first_k = g.cameras_v;
  for (int i = 0; i < base.count; ++i) {
    first_j = std::min(first_j, base.samples[static_cast<std::size_t>(i)].camera_j);
    first_k = std::min(first_k, base.samples[static_cast<std::size_t>(i)].camera_k);
  }
  const auto nudge = [&](int digit) {
    int n = nudges;
    for (int d = 0; d < digit; ++d) n /= 3;
    return (n % 3 - 1) * 2 * kDecisionMargin;
  };
  double sum[3] = {0, 0, 0};
  for (int b = 0; b < 2; ++b) {
    for (int a = 0; a < 2; ++a) {
      SlabHit h = hit;
      h.pixel_x += nudge(a);
      h.pixel_y += nudge(2 + b);
      const ReferenceSamples samples = reference_samples(g, scheme, h, shear);
      for (int i = 0; i < samples.count; ++i) {
        const ReferenceSample& sample = samples.samples[static_cast<std::size_t>(i)];
        if (sample.weight == 0 || sample.camera_j - first_j != a || sample.camera_k - first_k != b)
          continue;
        const std::uint8_t* p =
            lf.images[static_cast<std::size_t>(g.camera_index(sample.camera_j, sample.camera_k))] +
            3 * (static_cast<std::size_t>(sample.pixel_y) * g.image_width + sample.pixel_x);
        for (int c = 0; c < 3; ++c) sum[c] += sample.weight * p[c];
      }
    }
  }
  const auto to8 = [](double v) {
    return static_cast<std::uint8_t>(std::clamp(std::floor(v + 0.5), 0.0, 255.0));
  };
  return {to8(sum[0]), to8(sum[1]), to8(sum[2])};
}

bool close(Rgb8 a, Rgb8 b) {
  return std::abs(a.r - b.r) <= 1 && std::abs(a.g - b.g) <= 1 && std::abs(a.b - b.b) <= 1;
}

}  // namespace

Agreement compare_with_reference(const LightFieldView& lf, const Viewer& viewer,
                                 const RenderOptions& options, const Image& fast) {
  const SlabGeometry& g = lf.geometry;
  const ViewerRays rays(viewer);
  const FocalShear shear = focal_shear(g, viewer);
  Agreement a;
  for (int y = 0; y < viewer.height; ++y) {
    for (int x = 0; x < viewer.width; ++x) {
      ++a.pixels;
      const Ray ray = rays(x, y);
      SlabHit hit;
      const bool inside = intersect_slab(g, ray, hit);
      const bool direction_ok = ray.direction.z < 0;
      const Rgb8 got = fast.at(x, y);
      const Rgb8 expected =
          inside ? reference_value(lf, options.scheme, hit, shear) : options.background;
      a.covered += inside ? 1 : 0;
      if (close(got, expected)) continue;
      bool ambiguous = false, matched = false;
      if (direction_ok && !ambiguous_axes(g, options.scheme, hit, shear).empty()) {
        ambiguous = true;
        for_each_candidate(
            g, options.scheme, hit, shear, direction_ok, [&](const SlabHit& h, bool in) {
              matched = matched || close(got, in ? reference_value(lf, options.scheme, h, shear)
                                                 : options.background);
              for (int n = 0; n < 81 && in && !shear.zero() && !matched; ++n)
                matched = close(got, nudged_reference(lf, options.scheme, h, shear, n));
            });
      }
      a.ambiguous += ambiguous ? 1 : 0;
      if (!matched) {
        if (a.mismatched++ == 0) {
          std::ostringstream out;
          out << "pixel (" << x << "," << y << ") fast " << int{got.r} << "," << int{got.g} << ","
              << int{got.b} << " reference " << int{expected.r} << "," << int{expected.g} << ","
              << int{expected.b} << (inside ? " inside" : " outside") << " hit u=" << hit.grid_u
              << " v=" << hit.grid_v << " s=" << hit.pixel_x << " t=" << hit.pixel_y;
          a.first_mismatch = out.str();
        }
      }
    }
  }
  return a;
}

Footprint reference_footprint_bound(const SlabGeometry& g, const Viewer& viewer, Scheme scheme,
                                    int tile_size) {
  const TileGrid grid(g.image_width, g.image_height, tile_size);
  Footprint bound(g.camera_count(), grid);
  const ViewerRays rays(viewer);
  const FocalShear shear = focal_shear(g, viewer);
  for (int y = 0; y < viewer.height; ++y) {
    for (int x = 0; x < viewer.width; ++x) {
      const Ray ray = rays(x, y);
      SlabHit hit;
      intersect_slab(g, ray, hit);
      for_each_candidate(
          g, scheme, hit, shear, ray.direction.z < 0, [&](const SlabHit& h, bool in) {
            if (!in) return;
            const ReferenceSamples samples = reference_samples(g, scheme, h, shear);
            for (int i = 0; i < samples.count; ++i) {
              const ReferenceSample& s = samples.samples[static_cast<std::size_t>(i)];
              if (s.weight > 0)
                bound.add(g.camera_index(s.camera_j, s.camera_k),
                          grid.tile_at(s.pixel_x, s.pixel_y));
            }
          });
    }
  }
  return bound;
}

Image render_with_only_footprint(const TestLightField& lf, const Viewer& viewer,
                                 const RenderOptions& options, const Footprint& footprint) {
  const SlabGeometry& g = lf.geometry;
  std::vector<Image> partial(lf.images.size());
  LightFieldView view{g, std::vector<const std::uint8_t*>(lf.images.size(), nullptr)};
  for (int c = 0; c < g.camera_count(); ++c) {
    if (!footprint.contains_image(c)) continue;
    Image& image = partial[static_cast<std::size_t>(c)];
    image = lf.images[static_cast<std::size_t>(c)];
    for (int t = 0; t < footprint.grid().count(); ++t) {
      if (footprint.contains(c, t)) continue;
      const TileRect r = footprint.grid().rect(t);
      for (int y = r.y; y < r.y + r.height; ++y) {
        for (int x = r.x; x < r.x + r.width; ++x) image.set(x, y, {0xDE, 0xAD, 0x42});
      }
    }
    view.images[static_cast<std::size_t>(c)] = image.pixels.data();
  }
  Image out;
  render(view, viewer, options, out);
  return out;
}

Rgb8 LayeredScene::back_texture(double x, double y) {
  const auto level = [](double v) { return static_cast<std::uint8_t>(128 + 100 * v); };
  return {level(std::sin(4 * x) * std::cos(3 * y)), level(std::cos(5 * x + 2 * y)),
          level(std::sin(3 * y - 2 * x))};
}

Rgb8 LayeredScene::front_texture(double x, double y) {
  const auto level = [](double v) { return static_cast<std::uint8_t>(128 + 90 * v); };
  return {level(std::cos(7 * y)), level(std::sin(6 * x + y)), level(std::cos(4 * x - 5 * y))};
}

Rgb8 LayeredScene::trace(Vec3 origin, Vec3 through, double* depth) const {
  const Vec3 d = through - origin;
  const auto at = [&](double z) { return origin + d * ((-z - origin.z) / d.z); };
  const Vec3 f = at(front);
  if (f.x >= strip_min && f.x <= strip_max) {
    if (depth != nullptr) *depth = front;
    return front_texture(f.x, f.y);
  }
  const Vec3 b = at(back);
  if (depth != nullptr) *depth = back;
  return back_texture(b.x, b.y);
}

DecodedLightField LayeredScene::light_field() const {
  DecodedLightField lf{g, {}, {}};
  for (int k = 0; k < g.cameras_v; ++k) {
    for (int j = 0; j < g.cameras_u; ++j) {
      Image image(g.image_width, g.image_height);
      std::vector<float> depth(static_cast<std::size_t>(g.image_width) * g.image_height);
      for (int y = 0; y < g.image_height; ++y) {
        for (int x = 0; x < g.image_width; ++x) {
          double z = 0;
          image.set(x, y, trace(g.camera_position(j, k), g.focal_point(x, y), &z));
          depth[static_cast<std::size_t>(y) * g.image_width + x] = static_cast<float>(z);
        }
      }
      lf.images.push_back(std::move(image));
      lf.disparities.push_back(disparity_map_from_depth(g, depth));
    }
  }
  return lf;
}

Image LayeredScene::view(const Viewer& viewer) const {
  Image out(viewer.width, viewer.height);
  const ViewerRays rays(viewer);
  for (int y = 0; y < viewer.height; ++y) {
    for (int x = 0; x < viewer.width; ++x) {
      const Ray ray = rays(x, y);
      SlabHit hit;
      out.set(x, y,
              intersect_slab(g, ray, hit) ? trace(ray.origin, ray.origin + ray.direction)
                                          : Rgb8{0, 0, 0});
    }
  }
  return out;
}

TiledCopy cut_into_tiles(const DecodedLightField& lf, int tile_size) {
  const SlabGeometry& g = lf.geometry;
  TiledCopy copy{g, TileGrid(g.image_width, g.image_height, tile_size), {}, {}, {}, {}};
  for (int c = 0; c < g.camera_count(); ++c) {
    for (int t = 0; t < copy.grid.count(); ++t) {
      const TileRect r = copy.grid.rect(t);
      copy.images.push_back(
          crop(lf.images[static_cast<std::size_t>(c)], r.x, r.y, r.width, r.height));
      Image poison(r.width, r.height);
      for (int y = 0; y < r.height; ++y) {
        for (int x = 0; x < r.width; ++x) poison.set(x, y, {0xDE, 0xAD, 0x42});
      }
      copy.poison_images.push_back(std::move(poison));
      if (lf.disparities.empty()) continue;
      const std::vector<float>& map = lf.disparities[static_cast<std::size_t>(c)];
      std::vector<float> tile;
      for (int y = r.y; y < r.y + r.height; ++y) {
        const auto row = map.begin() + static_cast<std::ptrdiff_t>(y) * g.image_width + r.x;
        tile.insert(tile.end(), row, row + r.width);
      }
      copy.maps.push_back(std::move(tile));
      copy.poison_maps.emplace_back(static_cast<std::size_t>(r.width) * r.height, kPoisonDisparity);
    }
  }
  return copy;
}

TiledLightFieldView TiledCopy::view(const Footprint* only) const {
  TiledLightFieldView v{geometry, grid, {}, {}};
  for (std::size_t i = 0; i < images.size(); ++i) {
    const bool loaded = only == nullptr || only->contains(static_cast<int>(i) / grid.count(),
                                                          static_cast<int>(i) % grid.count());
    v.tiles.push_back((loaded ? images[i] : poison_images[i]).pixels.data());
    if (!maps.empty()) v.disparity_tiles.push_back((loaded ? maps[i] : poison_maps[i]).data());
  }
  return v;
}

int channel_difference(Rgb8 a, Rgb8 b) {
  return std::max({std::abs(a.r - b.r), std::abs(a.g - b.g), std::abs(a.b - b.b)});
}

bool depth_lookups_uniform(const LightFieldView& lf, const SlabHit& hit, double surface) {
  const SlabGeometry& g = lf.geometry;
  const double r = row_disparity_ratio(g);
  const int j0 = std::min(static_cast<int>(std::floor(hit.grid_u)), g.cameras_u - 2);
  const int k0 = std::min(static_cast<int>(std::floor(hit.grid_v)), g.cameras_v - 2);
  for (int k = k0; k <= k0 + 1; ++k) {
    for (int j = j0; j <= j0 + 1; ++j) {
      const float* map = lf.disparities[static_cast<std::size_t>(g.camera_index(j, k))];
      for (const double d : {0.0, surface}) {
        const int cx = static_cast<int>(std::floor(hit.pixel_x + (j - hit.grid_u) * d + 0.5));
        const int cy = static_cast<int>(std::floor(hit.pixel_y + (k - hit.grid_v) * r * d + 0.5));
        const auto value = [&](int x, int y) {
          x = std::clamp(x, 0, g.image_width - 1);
          y = std::clamp(y, 0, g.image_height - 1);
          return map[static_cast<std::size_t>(y) * g.image_width + x];
        };
        for (int y = cy - 2; y <= cy + 2; ++y) {
          for (int x = cx - 2; x <= cx + 2; ++x) {
            if (value(x, y) != value(cx, cy)) return false;
          }
        }
      }
    }
  }
  return true;
}

}  // namespace lf::testing
