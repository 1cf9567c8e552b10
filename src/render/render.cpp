// The fast renderer: per row, slab coordinates and taps for a chunk of pixels in vectorised
// arithmetic (kernel.h), then per pixel the scheme's weighted sum of its camera samples in exact
// fixed-point integer arithmetic (blend.h), eight or sixteen pixels at a time where the processor
// has AVX2 or AVX-512 (simd_avx2.h, simd_avx512.h).
#include "render/render.h"

#include <thread>
#include <vector>

#include "common/error.h"
#include "render/blend.h"
#include "render/kernel.h"
#if LF_RENDER_X86
#include "render/simd_avx2.h"
#include "render/simd_avx512.h"
#endif

namespace lf {
namespace {

using detail::blend_pixel;
using detail::ChunkTaps;
using detail::Sources;
using detail::sources;

// The portable loop over pixels [begin, end) of one chunk.
template <Scheme S>
inline void render_chunk(const Sources& src, const ChunkTaps& t, int begin, int end, Rgb8 background,
                         std::uint8_t* row) {
  for (int i = begin; i < end; ++i) {
    std::uint8_t* p = row + 3 * i;
    if (t.inside[i]) {
      blend_pixel<S>(src, t, i, p);
    } else {
      p[0] = background.r;
      p[1] = background.g;
      p[2] = background.b;
    }
  }
}

// Each instruction set's loop over one chunk: its taps (chunk_taps, inlined into the function of
// that target so that it vectorises for it), then its pixels. The vector loops blend groups of
// pixels with vector integer arithmetic where they qualify and fall back to the next narrower
// code for the rest; all give identical pixels, the arithmetic being exact.
struct Portable {
  template <Scheme S>
  static void chunk(const detail::FramePlan& plan, const detail::RowForms& forms, int x0, int n, ChunkTaps& t,
                    const Sources& src, Rgb8 background, std::uint8_t* row) {
    detail::chunk_taps<S>(plan, forms, x0, n, t);
    render_chunk<S>(src, t, 0, n, background, row);
  }
};

#if LF_RENDER_X86
template <Scheme S>
[[gnu::target("avx2")]] inline void blend_chunk_avx2(const Sources& src, const ChunkTaps& t, int begin, int end,
                                                     Rgb8 background, std::uint8_t* row) {
  int i = begin;
  for (; i + 8 <= end; i += 8) {
    if (!detail::avx2::blend8<S>(src, t, i, row + 3 * i)) render_chunk<S>(src, t, i, i + 8, background, row);
  }
  render_chunk<S>(src, t, i, end, background, row);
}

struct Avx2 {
  template <Scheme S>
  [[gnu::target("avx2")]] static void chunk(const detail::FramePlan& plan, const detail::RowForms& forms, int x0,
                                            int n, ChunkTaps& t, const Sources& src, Rgb8 background,
                                            std::uint8_t* row) {
    detail::chunk_taps<S>(plan, forms, x0, n, t);
    blend_chunk_avx2<S>(src, t, 0, n, background, row);
  }
};

struct Avx512 {
  template <Scheme S>
  [[gnu::target(LF_AVX512_TARGET)]] static void chunk(const detail::FramePlan& plan, const detail::RowForms& forms,
                                                      int x0, int n, ChunkTaps& t, const Sources& src,
                                                      Rgb8 background, std::uint8_t* row) {
    detail::chunk_taps<S>(plan, forms, x0, n, t);
    int i = 0;
    for (; i + 16 <= n; i += 16) {
      if (!detail::avx512::blend16<S>(src, t, i, row + 3 * i)) blend_chunk_avx2<S>(src, t, i, i + 16, background, row);
    }
    blend_chunk_avx2<S>(src, t, i, n, background, row);
  }
};
#endif

template <Scheme S, class Isa>
void render_rows_with(const LightFieldView& lf, const detail::FramePlan& plan, Rgb8 background, int y_begin,
                      int y_end, Image& out) {
  const Sources src = sources(lf);
  ChunkTaps t;
  for (int y = y_begin; y < y_end; ++y) {
    const detail::RowForms forms = detail::row_forms(plan, y);
    for (int x0 = 0; x0 < plan.width; x0 += detail::kChunk) {
      Isa::template chunk<S>(plan, forms, x0, std::min(detail::kChunk, plan.width - x0), t, src, background,
                             out.row(y) + 3 * x0);
    }
  }
}

template <Scheme S>
void render_rows(const LightFieldView& lf, const detail::FramePlan& plan, Rgb8 background, int y_begin, int y_end,
                 Image& out) {
  switch (detail::simd_level()) {
#if LF_RENDER_X86
    case detail::SimdLevel::kAvx512: render_rows_with<S, Avx512>(lf, plan, background, y_begin, y_end, out); return;
    case detail::SimdLevel::kAvx2: render_rows_with<S, Avx2>(lf, plan, background, y_begin, y_end, out); return;
#endif
    default: render_rows_with<S, Portable>(lf, plan, background, y_begin, y_end, out); return;
  }
}

}  // namespace

void render(const LightFieldView& lf, const Viewer& viewer, const RenderOptions& options, Image& out) {
  validate(lf.geometry);
  validate(lf.geometry, viewer);
  if (lf.images.size() != static_cast<std::size_t>(lf.geometry.camera_count())) {
    throw Error("light field has " + std::to_string(lf.images.size()) + " images, geometry needs " +
                std::to_string(lf.geometry.camera_count()));
  }
  if (out.width != viewer.width || out.height != viewer.height) out = Image(viewer.width, viewer.height);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  const int threads = std::clamp(options.threads, 1, std::max(1, viewer.height / 16));
  detail::dispatch_scheme(options.scheme, [&]<Scheme S>() {
    if (threads == 1) {
      render_rows<S>(lf, plan, options.background, 0, viewer.height, out);
      return;
    }
    std::vector<std::jthread> workers;
    for (int i = 1; i < threads; ++i) {
      workers.emplace_back([&, i] {
        render_rows<S>(lf, plan, options.background, viewer.height * i / threads,
                       viewer.height * (i + 1) / threads, out);
      });
    }
    render_rows<S>(lf, plan, options.background, 0, viewer.height / threads, out);
  });
}

}  // namespace lf
