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

// A textured back plane at z = -back and, in front of it at z = -front, a textured strip
// strip_min <= x <= strip_max (all y): images, depth maps and any view exact, with edges in depth.
struct LayeredScene {
  SlabGeometry g = small_geometry();
  double back = 4.0, front = 2.2;
  double strip_min = -0.35, strip_max = 0.25;

  static Rgb8 back_texture(double x, double y);
  static Rgb8 front_texture(double x, double y);
  // The first surface along the ray from `origin` through `through`, and its depth.
  Rgb8 trace(Vec3 origin, Vec3 through, double* depth = nullptr) const;
  DecodedLightField light_field() const;
  // The exact view, pixels whose ray misses the slab black as the renderer leaves them.
  Image view(const Viewer& viewer) const;
};

// A light field cut into separately stored tiles, images and disparity maps (when it has them), as
// on-demand clients hold it, and poison tiles of the same sizes: images of one colour, maps of a
// disparity far outside any the tests use, so that reading one shows in the pixels.
struct TiledCopy {
  SlabGeometry geometry;
  TileGrid grid;
  std::vector<Image> images, poison_images;           // camera-major, grid.count() each
  std::vector<std::vector<float>> maps, poison_maps;  // the same; empty without maps
  // Every tile, or with `only` just its tiles and the poison for the others.
  TiledLightFieldView view(const Footprint* only = nullptr) const;
};
TiledCopy cut_into_tiles(const DecodedLightField& light_field, int tile_size);
inline constexpr float kPoisonDisparity = -1000;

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
