#include "render/depth_map.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/error.h"

namespace lf {

double row_disparity_ratio(const SlabGeometry& g) {
  return -(g.pixel_pitch_s / g.camera_spacing_u) * (g.camera_spacing_v / g.pixel_pitch_t);
}

namespace {

// Depths to disparities, from `depth` into `out` (which may be the same values); returns the index
// of the first value that is not a depth (NaN, zero, negative), or the count when all are.
std::size_t convert_depths(const SlabGeometry& g, std::span<const float> depth, float* out) {
  // (1 - D / z) du / ds, with 1 / z = 0 for a ray that meets nothing.
  const double at_infinity = g.camera_spacing_u / g.pixel_pitch_s;
  for (std::size_t i = 0; i < depth.size(); ++i) {
    const float z = depth[i];
    if (!(z > 0)) return i;
    // A surface almost on the camera plane would move samples by more than any view can focus
    // on: held at that limit, so that every projection the renderer computes stays finite and
    // representable.
    const double d = (1.0 - g.focal_distance / static_cast<double>(z)) * at_infinity;
    out[i] = static_cast<float>(std::clamp(d, -kMaxFocalDisparity, kMaxFocalDisparity));
  }
  return depth.size();
}

}  // namespace

std::vector<float> disparity_map_from_depth(const SlabGeometry& g, std::span<const float> depth) {
  const std::size_t pixels = static_cast<std::size_t>(g.image_width) * g.image_height;
  if (depth.size() != pixels) {
    throw Error("depth map has " + std::to_string(depth.size()) + " values, the images " +
                std::to_string(pixels) + " pixels");
  }
  std::vector<float> disparity(pixels);
  if (const std::size_t i = convert_depths(g, depth, disparity.data()); i < pixels) {
    throw Error("depth map value " + std::to_string(depth[i]) + " at pixel (" +
                std::to_string(i % static_cast<std::size_t>(g.image_width)) + ", " +
                std::to_string(i / static_cast<std::size_t>(g.image_width)) +
                ") is not a depth in front of the cameras");
  }
  return disparity;
}

void disparities_from_depths(const SlabGeometry& g, std::span<float> values) {
  if (const std::size_t i = convert_depths(g, values, values.data()); i < values.size()) {
    throw Error("depth value " + std::to_string(values[i]) + " (value " + std::to_string(i) +
                " of the part) is not a depth in front of the cameras");
  }
}

namespace {

// What a light field without depth maps is told: where they come from.
std::string no_depth_maps(Scheme scheme, const std::string& has_none) {
  return "the " + to_string(scheme) + " scheme needs depth maps, and " + has_none +
         " (lfgen synth writes them; lfgen depth DATASET estimates them from the images)";
}

}  // namespace

void check_depth(const LightFieldView& lf, Scheme scheme) {
  if (!needs_depth(scheme)) return;
  if (lf.disparities.empty()) throw Error(no_depth_maps(scheme, "this light field has none"));
  if (lf.disparities.size() != static_cast<std::size_t>(lf.geometry.camera_count())) {
    throw Error("light field has " + std::to_string(lf.disparities.size()) +
                " depth maps, geometry needs " + std::to_string(lf.geometry.camera_count()));
  }
}

void check_depth(const TiledLightFieldView& lf, Scheme scheme) {
  if (!needs_depth(scheme)) return;
  if (lf.disparity_tiles.empty()) {
    throw Error(no_depth_maps(scheme, "this tiled light field has no disparity-map tiles"));
  }
  const std::size_t needed = static_cast<std::size_t>(lf.geometry.camera_count()) * lf.grid.count();
  if (lf.disparity_tiles.size() != needed) {
    throw Error("tiled light field has " + std::to_string(lf.disparity_tiles.size()) +
                " disparity-map tiles, geometry and grid need " + std::to_string(needed));
  }
}

}  // namespace lf
