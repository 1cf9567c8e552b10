// Scene depth as light fields carry it and the depth-corrected scheme reads it.
//
// A depth map is one camera's raster of S x T floats, rows top to bottom like its image: for each
// pixel, the depth of the first surface the camera's ray through that pixel's centre meets, as its
// distance in front of the camera plane (scene units: the point's -z), +infinity where the ray
// meets nothing. Datasets store depth maps (docs/dataset-format.md); the renderer reads them as
// disparity maps: the same rasters holding each surface point's focal disparity (geometry.h: the
// pixels along s it moves between neighbouring cameras along u), so that where a point projects
// into another camera is one multiply-add away.
#pragma once

#include <span>
#include <vector>

#include "render/geometry.h"
#include "render/light_field.h"
#include "render/scheme.h"

namespace lf {

// How far a point moves along the raster's rows, per camera step along v, for each pixel it moves
// along s per camera step along u (its disparity): -(ds / du)(dv / dt), negative because raster
// rows count downwards and cameras upwards (geometry.h's focal shear of the point's plane).
double row_disparity_ratio(const SlabGeometry& geometry);

// The disparities a light field's maps hold, at most: every value of every map lies in [low, high].
struct DisparityRange {
  double low = 0, high = 0;
  friend bool operator==(const DisparityRange&, const DisparityRange&) = default;
};

// One camera's disparity map from its depth map (both S x T): focal_disparity_from_depth of each
// value, du / ds for +infinity, held within +-kMaxFocalDisparity (a surface nearer the camera
// plane than any view can focus on is held at that limit). Throws lf::Error for a size other than S
// x T or a value that is not a depth (NaN, zero, negative: nothing in front of the cameras lies
// there).
std::vector<float> disparity_map_from_depth(const SlabGeometry& geometry,
                                            std::span<const float> depth);

// The same in place for any part of a map (a tile, as an on-demand client receives it): each of
// `values`, a depth, becomes its disparity. Throws lf::Error for a value that is not a depth.
void disparities_from_depths(const SlabGeometry& geometry, std::span<float> values);

// Throws lf::Error, saying how to get them, when `scheme` needs depth maps (needs_depth) and the
// light field has none, or a number of them other than its cameras'.
void check_depth(const LightFieldView& light_field, Scheme scheme);
// The same for the disparity maps' tiles: none, or a number other than its images' tiles.
void check_depth(const TiledLightFieldView& light_field, Scheme scheme);

}  // namespace lf
