// What the renderer reads: the slab geometry and one decoded RGB8 raster per camera.
#pragma once

#include <cstdint>
#include <vector>

#include "common/image.h"
#include "render/geometry.h"
#include "render/tiles.h"

namespace lf {

struct LightFieldView {
  SlabGeometry geometry;
  // geometry.camera_count() rasters of image_width x image_height x 3 bytes, indexed by
  // geometry.camera_index(j, k). A null entry is an image not loaded: the renderer never reads
  // it as long as it lies outside the frame's footprint (render/footprint.h), and for partly
  // loaded images only the footprint's tiles are read.
  std::vector<const std::uint8_t*> images;
  // The scene's depth as disparity maps (render/depth_map.h), by camera index, or empty when the
  // light field has none: only the depth-corrected scheme reads them. A null entry is a map not
  // loaded, read under the same rule as the images.
  std::vector<const float*> disparities{};
};

// A light field held as separately stored tiles, as on-demand clients hold it: tile t of camera
// c is its own RGB8 block of grid.rect(t).width x height pixels (rows of that width), at
// tiles[c * grid.count() + t]; null when not loaded. Only the tiles of a frame's footprint
// (render/footprint.h, computed with this grid) are read.
struct TiledLightFieldView {
  SlabGeometry geometry;
  TileGrid grid;
  std::vector<const std::uint8_t*> tiles;
  // The disparity maps (render/depth_map.h) cut by the same grid, or empty when the light field has
  // none: tile t of camera c's map is its own block of grid.rect(t).width x height floats (rows of
  // that width) at disparity_tiles[c * grid.count() + t], null when not loaded. Only the
  // depth-corrected scheme reads them, and only those of its footprint (compute_depth_footprint).
  std::vector<const float*> disparity_tiles{};
};

// A light field held whole in memory: one decoded raster per camera.
struct DecodedLightField {
  SlabGeometry geometry;
  std::vector<Image> images;                      // by camera index
  std::vector<std::vector<float>> disparities{};  // by camera index; empty without depth

  LightFieldView view() const {
    LightFieldView v{geometry, {}, {}};
    v.images.reserve(images.size());
    for (const Image& image : images) v.images.push_back(image.pixels.data());
    v.disparities.reserve(disparities.size());
    for (const std::vector<float>& map : disparities) v.disparities.push_back(map.data());
    return v;
  }
};

}  // namespace lf
