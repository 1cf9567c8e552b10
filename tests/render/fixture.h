// Light fields for renderer tests, and the comparison of the fast path with the reference.
#pragma once

#include <string>
#include <vector>

#include "common/image.h"
#include "render/footprint.h"
#include "render/geometry.h"
#include "render/light_field.h"
#include "render/render.h"

namespace lf::testing {

struct TestLightField {
  SlabGeometry geometry;
  std::vector<Image> images;
  LightFieldView view() const;
};

// A small slab with unequal sides and pitches, so no symmetry hides an index mix-up.
SlabGeometry small_geometry();
// Every camera image random noise.
TestLightField noise_light_field(const SlabGeometry& geometry, std::uint64_t seed);

// A light field of a textured plane at z = -depth, and the view of it from any point of the camera
// plane through the focal rectangle: exact images, no ray tracer needed.
struct PlaneScene {
  SlabGeometry g;
  double depth;
  Rgb8 texture(double x, double y) const;
  // Raster pixel (x, y) seen from `from` through its focal-plane centre.
  Rgb8 seen(Vec3 from, int x, int y) const;
  Image view_from(Vec3 from) const;
  TestLightField light_field() const;
};

// How a fast render compares with the reference, pixel by pixel. A pixel is ambiguous when its
// reference coordinates lie within kDecisionMargin of a discontinuity of the scheme (the slab's
// edges, the half-way points of a nearest-neighbour axis): float and double may legitimately
// choose differently there, so it passes if it is within 1 of the reference on either side.
inline constexpr double kDecisionMargin = 1e-3;
struct Agreement {
  int pixels = 0;
  int covered = 0;
  int ambiguous = 0;
  int mismatched = 0;
  std::string first_mismatch;
};
Agreement compare_with_reference(const LightFieldView& light_field, const Viewer& viewer,
                                 const RenderOptions& options, const Image& fast);

// Every (camera, tile) that some pixel's reference samples read with non-zero weight, on either
// side of a decision for ambiguous pixels: a footprint must lie within it.
Footprint reference_footprint_bound(const SlabGeometry& geometry, const Viewer& viewer,
                                    Scheme scheme, int tile_size);

// Renders with only the footprint loaded: images outside it are null, tiles outside it are
// overwritten with garbage. Must equal a render with everything loaded.
Image render_with_only_footprint(const TestLightField& light_field, const Viewer& viewer,
                                 const RenderOptions& options, const Footprint& footprint);

// The largest difference of two pixels' channels.
int channel_difference(Rgb8 a, Rgb8 b);

// For the depth-corrected scheme: whether every disparity map value the lookups of a ray meeting
// the slab at `hit` can reach, with `surface` the reference's surface (reference_depth_samples),
// is the same: each cell camera's map constant over 5 x 5 pixels around where the ray crosses the
// focal rectangle and around where the surface projects. There float and double decide alike.
bool depth_lookups_uniform(const LightFieldView& light_field, const SlabHit& hit, double surface);

}  // namespace lf::testing
