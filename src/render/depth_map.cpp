#include "render/depth_map.h"

#include <cmath>
#include <string>

#include "common/error.h"

namespace lf {

std::vector<float> disparity_map_from_depth(const SlabGeometry& g, std::span<const float> depth) {
  const std::size_t pixels = static_cast<std::size_t>(g.image_width) * g.image_height;
  if (depth.size() != pixels) {
    throw Error("depth map has " + std::to_string(depth.size()) + " values, the images " +
                std::to_string(pixels) + " pixels");
  }
  // (1 - D / z) du / ds, with 1 / z = 0 for a ray that meets nothing.
  const double at_infinity = g.camera_spacing_u / g.pixel_pitch_s;
  std::vector<float> disparity(pixels);
  for (std::size_t i = 0; i < pixels; ++i) {
    const float z = depth[i];
    if (!(z > 0)) {
      throw Error("depth map value " + std::to_string(z) + " at pixel (" +
                  std::to_string(i % static_cast<std::size_t>(g.image_width)) + ", " +
                  std::to_string(i / static_cast<std::size_t>(g.image_width)) +
                  ") is not a depth in front of the cameras");
    }
    disparity[i] =
        static_cast<float>((1.0 - g.focal_distance / static_cast<double>(z)) * at_infinity);
  }
  return disparity;
}

}  // namespace lf
