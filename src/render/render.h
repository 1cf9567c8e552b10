// Rendering a novel view from a light field: the fast path every program uses, and the
// straightforward double-precision reference it is tested against.
#pragma once

#include "common/image.h"
#include "render/geometry.h"
#include "render/light_field.h"
#include "render/scheme.h"

namespace lf {

struct RenderOptions {
  Scheme scheme = Scheme::kUVBilinear;
  Rgb8 background{0, 0, 0};  // for rays that miss the slab
  int threads = 1;           // rows are split into this many bands
};

// Renders `viewer` into `out` (resized to the viewer's size; its buffer is reused when it
// already has that size). Throws lf::Error for an invalid geometry or viewer, before reading
// any image. The result is within 1 per channel of render_reference().
void render(const LightFieldView& light_field, const Viewer& viewer, const RenderOptions& options,
            Image& out);

// The same for a light field held as tiles; identical pixels to render() of the same data.
void render(const TiledLightFieldView& light_field, const Viewer& viewer,
            const RenderOptions& options, Image& out);

// Equations 4.1-4.5 evaluated per pixel in double precision, one ray at a time.
void render_reference(const LightFieldView& light_field, const Viewer& viewer,
                      const RenderOptions& options, Image& out);

}  // namespace lf
