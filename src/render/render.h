// Rendering a novel view from a light field: the fast path every program uses, and the
// straightforward double-precision reference it is tested against.
#pragma once

#include "common/image.h"
#include "common/yuv_image.h"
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

// The same frames as the JPEG encoder's YCbCr planes, in `out`'s layout (out.subsampling; its
// buffer is reused): each pair of rows (each row at 4:4:4) is blended into a small RGB band and
// converted while it is in the first-level cache, by the instruction set's vector code. The
// planes are exactly libjpeg's conversion of render()'s pixels (common/yuv_image.h), so a JPEG
// made from them is the one made from those pixels (but for the edge blocks of unaligned 4:2:0
// frames, yuv_image.h), without the encoder's colour conversion and without the RGB frame ever
// being written out.
void render(const LightFieldView& light_field, const Viewer& viewer, const RenderOptions& options,
            YuvImage& out);
void render(const TiledLightFieldView& light_field, const Viewer& viewer,
            const RenderOptions& options, YuvImage& out);

// Equations 4.1-4.5 evaluated per pixel in double precision, one ray at a time.
void render_reference(const LightFieldView& light_field, const Viewer& viewer,
                      const RenderOptions& options, Image& out);

}  // namespace lf
