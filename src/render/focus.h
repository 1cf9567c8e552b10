// Auto-focus: the focal plane on which the cameras a view interpolates agree best (the
// photo-consistency of Isaksen et al.'s dynamic reparameterization), cheap enough to run per frame.
// docs/geometry.md "Focal depth" has the long form.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "render/geometry.h"
#include "render/light_field.h"

namespace lf {

// Where a scene lies, when known (a dataset's manifest says, docs/dataset-format.md "focus"): the
// nearest and farthest depths its cameras see (scene units, in front of the camera plane) and the
// focal depth that renders it best on one plane. lfgen synth writes the ray tracer's.
struct SceneFocus {
  double recommended_depth = 0;
  double nearest = 0, farthest = 0;
  friend bool operator==(const SceneFocus&, const SceneFocus&) = default;
};

// The plane that best renders depths in [nearest, farthest] (Chai et al. 2000, plenoptic
// sampling): the harmonic mean of the two.
SceneFocus scene_focus_of_depths(double nearest, double farthest);

// How a view chooses its focal plane, as the tools' --focus takes it: "plane" (the slab's own,
// the default), "depth=F" (the plane z = -F, scene units; "inf" for parallel rays),
// "disparity=D" (pixels per camera step along s), "recommended" (the dataset's) or "auto"
// (auto_focus below, per view).
struct FocusSpec {
  enum class Kind { kSlabPlane, kDepth, kDisparity, kRecommended, kAuto };
  Kind kind = Kind::kSlabPlane;
  double value = 0;  // the depth or the disparity
};

// Throws lf::Error saying what is accepted.
FocusSpec parse_focus(std::string_view text);
std::string to_string(const FocusSpec& focus);

// The disparity a spec names, for `geometry`; `recommended_depth` is the dataset's, if it has one
// (SceneFocus, or METADATA's). Throws lf::Error for "recommended" without one, for a depth of 0,
// and for "auto" (which needs the images: auto_focus).
double focal_disparity_of(const FocusSpec& focus, const SlabGeometry& geometry,
                          std::optional<double> recommended_depth);

// The disparities searched, pixels per camera step along s (Viewer::focal_disparity).
struct FocusRange {
  double min_disparity = -2;
  double max_disparity = 2;
};

// The range auto-focus searches: the disparities of the scene's depth range widened by a tenth
// each side when it is known, otherwise +-2% of the image width per camera step (at least +-2).
FocusRange focus_range(const SlabGeometry& geometry, const std::optional<SceneFocus>& scene);

// A rectangle of the output raster (pixels [x, x + width) x [y, y + height)).
struct PixelWindow {
  int x = 0, y = 0, width = 0, height = 0;
};

struct FocusOptions {
  FocusRange range;
  int samples = 256;  // output pixels sampled, on a regular grid over the view (or the window)
  std::optional<PixelWindow> window = std::nullopt;  // only this part of the view (clipped to it)
};

struct FocusResult {
  double disparity = 0;  // the best plane; 0 when no sampled pixel sees two cameras
  int pixels = 0;        // sampled pixels whose rays meet the slab between cameras
  double cost = 0;       // at the best plane: mean capped variance across cameras per pixel
};

// For each sampled pixel whose ray meets the slab, the four cameras around where it crosses the
// camera plane, weighted as uv-bilinear weighs them; for each candidate plane, their samples
// where that plane puts them (bilinear in s and t); the candidate's cost is the sum over pixels of
// the weighted variance of those samples across the cameras, capped per pixel so that occlusions
// and specular highlights do not outvote the rest. Candidates: 17 over the range, then 9 around the
// best at a quarter of that spacing, then the minimum of a parabola through the best three.
// Pixels reading an image that is not loaded are skipped. Throws lf::Error for an invalid
// geometry or viewer.
FocusResult auto_focus(const LightFieldView& light_field, const Viewer& viewer,
                       const FocusOptions& options);

// Where a captured scene lies, from its images alone (lfgen import writes it): auto-focus over
// each of 4 x 4 tiles of the view from the middle of the grid's central cell (only the four
// cameras around it are read; the others may be absent), each tile's plane a depth; the nearest
// and farthest of those and their harmonic mean. Nothing if no tile's plane lies in front of the
// camera plane.
std::optional<SceneFocus> estimate_scene_focus(const LightFieldView& light_field, FocusRange range);
// The four cameras estimate_scene_focus reads, as camera indices.
std::vector<int> scene_focus_cameras(const SlabGeometry& geometry);

}  // namespace lf
