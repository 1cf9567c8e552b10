// The reference interpolation, exposed for tests and benchmarks: which camera pixels a ray
// combines and with what weights, exactly as the thesis's equations 4.1-4.5.
#pragma once

#include <array>

#include "common/image.h"
#include "render/geometry.h"
#include "render/light_field.h"
#include "render/scheme.h"

namespace lf {

struct ReferenceSample {
  int camera_j = 0, camera_k = 0;  // which image
  int pixel_x = 0, pixel_y = 0;    // which raster pixel of it
  double weight = 0;
};

struct ReferenceSamples {
  int count = 0;
  std::array<ReferenceSample, 16> samples;
};

// The samples for a ray that hits the slab at `hit` (intersect_slab returned true), on the focal
// plane `shear` says (the slab's own by default). Weights may be zero (a ray exactly on a camera
// or pixel centre); they are in [0, 1] and sum to 1. A camera's sample moved off its image by the
// shear takes the image's border pixel.
ReferenceSamples reference_samples(const SlabGeometry& geometry, Scheme scheme, const SlabHit& hit,
                                   FocalShear shear = {});

// The depth-corrected scheme's samples for that ray (render/depth_corrected.h), read from the
// light field's disparity maps (which must be loaded for the cell's cameras: lf::Error
// otherwise); `surface_disparity`, if not null, receives the disparity of the surface the ray was
// found to meet.
ReferenceSamples reference_depth_samples(const LightFieldView& light_field, const SlabHit& hit,
                                         double* surface_disparity = nullptr);

// The weighted sum of the scheme's samples (of reference_samples, or for the depth-corrected
// scheme reference_depth_samples), rounded to 8 bits; zero-weight samples are not read.
Rgb8 reference_value(const LightFieldView& light_field, Scheme scheme, const SlabHit& hit,
                     FocalShear shear = {});

}  // namespace lf
