// Depth from the images alone: each camera's depth map (render/depth_map.h) estimated by a plane
// sweep in disparity over its grid neighbours, for light fields that come without depth (real
// captures, lfgen depth). docs/dataset-format.md "Estimated depth" has the long form.
//
// For one camera and each candidate disparity d, every neighbour (j, k) at grid offset (dj, dk)
// (the eight directions at 1, 2, 4, ... steps) is sampled where a point of that disparity seen at
// raster (x, y) appears in it: (x + dj d, y + dk d ry), ry = -(ds/du)(dv/dt) (rows count downwards,
// cameras upwards). The per-pixel cost of a neighbour is the truncated absolute colour difference;
// the neighbours are grouped into the four half-neighbourhoods left, right, below and above, each
// half's mean cost is summed over a square window, and a pixel's cost is the least of its halves,
// so that a point hidden from the cameras on one side is still matched by those on the other
// (occlusion awareness). Winner takes all over the candidates, refined between planes by the
// parabola through the best three, then optionally a colour-weighted median of the disparities.
#pragma once

#include <functional>
#include <optional>
#include <vector>

#include "common/progress.h"
#include "render/focus.h"
#include "render/light_field.h"

namespace lf {

struct DepthEstimateOptions {
  // The disparities swept, pixels per camera step along s (Viewer::focal_disparity). The largest
  // may be du / ds (infinitely far) but no more: that would put points behind the camera plane.
  FocusRange range;
  int planes = 64;  // candidate disparities, evenly spaced over the range (3..1024)
  // Neighbours in the eight grid directions at 1, 2, 4, ... grid steps, up to this many (1..64):
  // the near ones match most reliably, the far ones pin the disparity down.
  int neighbourhood = 4;
  int window = 2;               // the cost is summed over (2 window + 1)^2 pixels (0..16)
  float truncation = 40;        // per-pixel cost cap: absolute differences summed over RGB, levels
  bool occlusion_aware = true;  // least of the half-neighbourhoods; false: all neighbours' mean
  bool refine = true;           // a colour-weighted median of the disparities after the sweep
};

// The defaults for a light field of this geometry: the range auto-focus searches (the scene's
// depth range widened by a tenth when known, else +-2% of the image width; render/focus.h), its
// largest disparity at most du / ds, and one plane per eighth of a pixel over it (16..128).
DepthEstimateOptions default_depth_estimate_options(const SlabGeometry& geometry,
                                                    const std::optional<SceneFocus>& scene);

// Throws lf::Error naming the unusable option (a range that is not a finite, non-empty interval
// within +-kMaxFocalDisparity or reaches beyond du / ds; planes, neighbourhood, window or
// truncation out of range).
void validate(const SlabGeometry& geometry, const DepthEstimateOptions& options);

// One camera's disparity map (S x T, raster order), in pixels per camera step along s. Throws
// lf::Error for invalid options, or a camera or neighbour image that is not loaded.
std::vector<float> estimate_disparity_map(const LightFieldView& light_field, int camera,
                                          const DepthEstimateOptions& options);

// Every camera's depth map (render/depth_map.h: distance in front of the camera plane, +infinity
// for du / ds), by camera index, `threads` cameras at a time, advancing `progress` (if any) per
// camera. `stop` (if set) is polled between cameras; when it returns true the work is abandoned
// with an lf::Error.
std::vector<std::vector<float>> estimate_depth_maps(const LightFieldView& light_field,
                                                    const DepthEstimateOptions& options,
                                                    int threads, Progress* progress = nullptr,
                                                    const std::function<bool()>& stop = {});

}  // namespace lf
