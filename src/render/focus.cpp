#include "render/focus.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "common/error.h"
#include "common/parse.h"

namespace lf {
namespace {

// What one sampled pixel needs to price a plane: where its ray crosses both planes, its four
// cameras' images and their uv-bilinear weights.
struct Probe {
  float px, py;        // the ray's raster coordinates on the slab's plane
  float du[2], dv[2];  // (j - grid_u) and (k - grid_v) of the cameras' columns and rows
  float weight[4];     // corners u0v0, u1v0, u0v1, u1v1
  const std::uint8_t* image[4];
};

struct Sampler {
  int width, height;
  std::size_t row_bytes;
  float max_x, max_y;

  // Bilinear in s and t at raster (x, y), clamped onto the image; into rgb[0..2].
  void sample(const std::uint8_t* image, float x, float y, float* rgb) const {
    x = std::clamp(x, 0.0f, max_x);
    y = std::clamp(y, 0.0f, max_y);
    const int x0 = std::min(static_cast<int>(x), width - 2);
    const int y0 = std::min(static_cast<int>(y), height - 2);
    const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
    const std::uint8_t* p = image + row_bytes * static_cast<std::size_t>(y0) + 3 * x0;
    const std::uint8_t* q = p + row_bytes;
    for (int c = 0; c < 3; ++c) {
      const float top = p[c] + fx * (p[3 + c] - p[c]);
      const float bottom = q[c] + fx * (q[3 + c] - q[c]);
      rgb[c] = top + fy * (bottom - top);
    }
  }
};

// Per pixel at most this much (summed over the channels, in squared 8-bit levels): a pixel whose
// cameras see different surfaces whatever the plane counts as much as a badly focused one, no more.
constexpr float kCostCap = 3 * 32.0f * 32.0f;

double plane_cost(const std::vector<Probe>& probes, const Sampler& sampler, double shear_x,
                  double shear_y) {
  double total = 0;
  const float sx = static_cast<float>(shear_x), sy = static_cast<float>(shear_y);
  for (const Probe& p : probes) {
    float rgb[4][3];
    for (int corner = 0; corner < 4; ++corner) {
      const float x = p.px + p.du[corner & 1] * sx, y = p.py + p.dv[corner >> 1] * sy;
      sampler.sample(p.image[corner], x, y, rgb[corner]);
    }
    float variance = 0;
    for (int c = 0; c < 3; ++c) {
      float mean = 0;
      for (int corner = 0; corner < 4; ++corner) mean += p.weight[corner] * rgb[corner][c];
      for (int corner = 0; corner < 4; ++corner) {
        const float d = rgb[corner][c] - mean;
        variance += p.weight[corner] * d * d;
      }
    }
    total += std::min(variance, kCostCap);
  }
  return total;
}

}  // namespace

FocusSpec parse_focus(std::string_view text) {
  const auto number = [&](std::string_view digits) {
    if (digits == "inf" || digits == "infinity") return std::numeric_limits<double>::infinity();
    try {
      return parse_double(digits);
    } catch (const Error& e) {
      throw Error("focus \"" + std::string(text) + "\": " + e.what());
    }
  };
  using Kind = FocusSpec::Kind;
  if (text == "plane") return {Kind::kSlabPlane, 0};
  if (text == "recommended") return {Kind::kRecommended, 0};
  if (text == "auto") return {Kind::kAuto, 0};
  if (text.starts_with("depth=")) {
    const double depth = number(text.substr(6));
    if (depth == 0) throw Error("focus depth 0 is the camera plane, which no view can focus on");
    return {Kind::kDepth, depth};
  }
  if (text.starts_with("disparity=")) return {Kind::kDisparity, number(text.substr(10))};
  throw Error("focus \"" + std::string(text) +
              "\" is not plane, recommended, auto, depth=F or disparity=D");
}

namespace {

// The shortest text that reads back as `v`.
std::string format_number(double v) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  return ec == std::errc() ? std::string(buffer, end) : std::to_string(v);
}

}  // namespace

std::string to_string(const FocusSpec& focus) {
  switch (focus.kind) {
    case FocusSpec::Kind::kSlabPlane:
      return "plane";
    case FocusSpec::Kind::kRecommended:
      return "recommended";
    case FocusSpec::Kind::kAuto:
      return "auto";
    case FocusSpec::Kind::kDepth:
      return "depth=" + format_number(focus.value);
    case FocusSpec::Kind::kDisparity:
      return "disparity=" + format_number(focus.value);
  }
  return "plane";
}

SceneFocus scene_focus_of_depths(double nearest, double farthest) {
  return {2 / (1 / nearest + 1 / farthest), nearest, farthest};
}

double focal_disparity_of(const FocusSpec& focus, const SlabGeometry& g,
                          std::optional<double> recommended_depth) {
  switch (focus.kind) {
    case FocusSpec::Kind::kSlabPlane:
      return 0;
    case FocusSpec::Kind::kDisparity:
      return focus.value;
    case FocusSpec::Kind::kDepth:
      return focal_disparity_from_depth(g, focus.value);
    case FocusSpec::Kind::kRecommended:
      if (!recommended_depth)
        throw Error("focus \"recommended\": the dataset recommends no focal depth");
      return focal_disparity_from_depth(g, *recommended_depth);
    case FocusSpec::Kind::kAuto:
      break;
  }
  throw Error("focus \"auto\" is chosen per view from the images (auto_focus)");
}

FocusRange focus_range(const SlabGeometry& g, const std::optional<SceneFocus>& scene) {
  if (!scene) {
    const double reach = std::max(2.0, 0.02 * g.image_width);
    return {-reach, reach};
  }
  const double a = focal_disparity_from_depth(g, scene->nearest);
  const double b = focal_disparity_from_depth(g, scene->farthest);
  const double margin = 0.1 * std::abs(b - a);
  return {std::min(a, b) - margin, std::max(a, b) + margin};
}

FocusResult auto_focus(const LightFieldView& lf, const Viewer& viewer,
                       const FocusOptions& options) {
  const SlabGeometry& g = lf.geometry;
  validate(g);
  validate(g, viewer);
  if (!(options.range.min_disparity <= options.range.max_disparity) ||
      !std::isfinite(options.range.min_disparity) || !std::isfinite(options.range.max_disparity)) {
    throw Error("focus search range [" + std::to_string(options.range.min_disparity) + ", " +
                std::to_string(options.range.max_disparity) + "] is not a finite interval");
  }
  if (lf.images.size() != static_cast<std::size_t>(g.camera_count()))
    throw Error("light field has " + std::to_string(lf.images.size()) + " images, geometry needs " +
                std::to_string(g.camera_count()));

  // The sampled pixels: a regular grid over the view (or its window) with about `samples` points.
  PixelWindow area{0, 0, viewer.width, viewer.height};
  if (options.window) {
    const PixelWindow& w = *options.window;
    const int x0 = std::clamp(w.x, 0, viewer.width), y0 = std::clamp(w.y, 0, viewer.height);
    const int x1 = std::clamp(w.x + w.width, x0, viewer.width);
    const int y1 = std::clamp(w.y + w.height, y0, viewer.height);
    area = {x0, y0, x1 - x0, y1 - y0};
    if (area.width == 0 || area.height == 0) return {};
  }
  const int wanted = std::max(1, options.samples);
  const int columns = std::clamp(static_cast<int>(std::lround(std::sqrt(
                                     static_cast<double>(wanted) * area.width / area.height))),
                                 1, area.width);
  const int rows = std::clamp(wanted / columns, 1, area.height);
  thread_local std::vector<Probe> probes;
  probes.clear();
  const ViewerRays rays(viewer);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      const double x = area.x + std::floor((c + 0.5) * area.width / columns);
      const double y = area.y + std::floor((r + 0.5) * area.height / rows);
      SlabHit hit;
      if (!intersect_slab(g, rays(x, y), hit)) continue;
      const int j = std::min(static_cast<int>(hit.grid_u), g.cameras_u - 2);
      const int k = std::min(static_cast<int>(hit.grid_v), g.cameras_v - 2);
      const double wu = hit.grid_u - j, wv = hit.grid_v - k;
      Probe p;
      p.px = static_cast<float>(std::clamp(hit.pixel_x, 0.0, g.image_width - 1.0));
      p.py = static_cast<float>(std::clamp(hit.pixel_y, 0.0, g.image_height - 1.0));
      p.du[0] = static_cast<float>(j - hit.grid_u);
      p.du[1] = p.du[0] + 1;
      p.dv[0] = static_cast<float>(k - hit.grid_v);
      p.dv[1] = p.dv[0] + 1;
      bool loaded = true;
      for (int corner = 0; corner < 4; ++corner) {
        const double w = ((corner & 1) != 0 ? wu : 1 - wu) * ((corner >> 1) != 0 ? wv : 1 - wv);
        p.weight[corner] = static_cast<float>(w);
        p.image[corner] = lf.images[static_cast<std::size_t>(
            g.camera_index(j + (corner & 1), k + (corner >> 1)))];
        loaded = loaded && p.image[corner] != nullptr;
      }
      if (loaded) probes.push_back(p);
    }
  }
  FocusResult result;
  result.pixels = static_cast<int>(probes.size());
  if (probes.empty()) return result;

  const Sampler sampler{g.image_width, g.image_height, static_cast<std::size_t>(g.image_width) * 3,
                        static_cast<float>(g.image_width - 1),
                        static_cast<float>(g.image_height - 1)};
  // The t shear per unit of s disparity (geometry.h's focal_shear).
  Viewer unit = viewer;
  unit.focal_disparity = 1;
  const double t_per_s = focal_shear(g, unit).y;
  const auto cost = [&](double disparity) {
    return plane_cost(probes, sampler, disparity, disparity * t_per_s);
  };
  // The best of `n` candidates from `first` in steps of `step`, and its neighbours' costs.
  struct Best {
    double disparity, cost, below, above;
    bool interior;
  };
  const auto search = [&](double first, double step, int n) {
    std::vector<double> costs(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) costs[static_cast<std::size_t>(i)] = cost(first + i * step);
    const auto at = static_cast<int>(std::min_element(costs.begin(), costs.end()) - costs.begin());
    const bool interior = at > 0 && at < n - 1;
    return Best{first + at * step, costs[static_cast<std::size_t>(at)],
                interior ? costs[static_cast<std::size_t>(at - 1)] : 0,
                interior ? costs[static_cast<std::size_t>(at + 1)] : 0, interior};
  };
  const FocusRange& range = options.range;
  const double coarse = (range.max_disparity - range.min_disparity) / 16;
  Best best = search(range.min_disparity, coarse, coarse > 0 ? 17 : 1);
  if (coarse > 0) {
    const double fine = coarse / 4;
    best = search(best.disparity - coarse, fine, 9);
    result.disparity = best.disparity;
    // The parabola through the best and its neighbours, where it has a minimum between them.
    const double curvature = best.below - 2 * best.cost + best.above;
    if (best.interior && curvature > 0) {
      const double offset = 0.5 * fine * (best.below - best.above) / curvature;
      result.disparity += std::clamp(offset, -fine, fine);
    }
  } else {
    result.disparity = best.disparity;
  }
  result.cost = best.cost / static_cast<double>(probes.size());
  return result;
}

namespace {

// The grid's central cell, by its first camera (j, k): cameras j, j+1 and rows k, k+1.
struct Cell {
  int j, k;
};
Cell central_cell(const SlabGeometry& g) {
  return {(g.cameras_u - 2) / 2, (g.cameras_v - 2) / 2};
}

}  // namespace

std::vector<int> scene_focus_cameras(const SlabGeometry& g) {
  const auto [j, k] = central_cell(g);
  return {g.camera_index(j, k), g.camera_index(j + 1, k), g.camera_index(j, k + 1),
          g.camera_index(j + 1, k + 1)};
}

std::optional<SceneFocus> estimate_scene_focus(const LightFieldView& lf, FocusRange range) {
  const SlabGeometry& g = lf.geometry;
  const auto [j, k] = central_cell(g);
  const Vec3 a = g.camera_position(j, k), b = g.camera_position(j + 1, k + 1);
  const Viewer viewer =
      default_viewer(g, {0.5 * (a.x + b.x), 0.5 * (a.y + b.y), 0}, g.image_width, g.image_height);
  constexpr int kTiles = 4;
  double nearest = std::numeric_limits<double>::infinity(), farthest = 0;
  for (int ty = 0; ty < kTiles; ++ty) {
    for (int tx = 0; tx < kTiles; ++tx) {
      const FocusOptions options{
          range, 64,
          PixelWindow{tx * viewer.width / kTiles, ty * viewer.height / kTiles,
                      viewer.width / kTiles, viewer.height / kTiles}};
      const FocusResult found = auto_focus(lf, viewer, options);
      if (found.pixels < 16) continue;
      const double depth = focal_depth_from_disparity(g, found.disparity);
      if (!(depth > 0) || !std::isfinite(depth)) continue;
      nearest = std::min(nearest, depth);
      farthest = std::max(farthest, depth);
    }
  }
  if (!(nearest <= farthest)) return std::nullopt;
  return scene_focus_of_depths(nearest, farthest);
}

}  // namespace lf
