// What the renderer reads: the slab geometry and one decoded RGB8 raster per camera.
#pragma once

#include <cstdint>
#include <vector>

#include "render/geometry.h"

namespace lf {

struct LightFieldView {
  SlabGeometry geometry;
  // geometry.camera_count() rasters of image_width x image_height x 3 bytes, indexed by
  // geometry.camera_index(j, k). A null entry is an image not loaded: the renderer never reads
  // it as long as it lies outside the frame's footprint (render/footprint.h), and for partly
  // loaded images only the footprint's tiles are read.
  std::vector<const std::uint8_t*> images;
};

}  // namespace lf
