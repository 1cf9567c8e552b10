// Internal to src/render: the fast path's per-pixel blend in exact fixed-point integer arithmetic,
// one specialised form per scheme, and the portable loop over a chunk's pixels. Every instruction
// set's loop (loops_portable.cpp, loops_avx2.cpp, loops_avx512.cpp) computes exactly these values.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image.h"
#include "render/isa_namespace.h"
#include "render/kernel.h"
#include "render/light_field.h"

namespace lf::detail {

// What the per-pixel code needs of the light field: whole camera rasters. (render_tiles.cpp has
// the same interface over separately stored tiles.) Data only, shared by every instruction set's
// loops; camera_pixel() below finds a pixel in it.
struct Sources {
  const std::uint8_t* const* images;  // by camera index
  int cameras_u;
  std::size_t row_bytes;    // of a camera image
  std::size_t image_bytes;  // of a camera image: vector loads must end within it
};

}  // namespace lf::detail

namespace lf::detail::inline LF_RENDER_ISA {

// Raster pixel (x, y) of camera (j, k).
inline const std::uint8_t* camera_pixel(const Sources& src, int j, int k, int x, int y) {
  return src.images[k * src.cameras_u + j] + src.row_bytes * static_cast<std::size_t>(y) +
         3 * static_cast<std::size_t>(x);
}

inline Sources sources(const LightFieldView& lf) {
  return {lf.images.data(), lf.geometry.cameras_u,
          static_cast<std::size_t>(lf.geometry.image_width) * 3, lf.geometry.image_bytes()};
}

// Sums of w_a w_b p over two axes' taps are exact in 32 bits: weights at most 2^10 each, samples
// at most 255, so at most 255 * 2^20. Rounding to nearest, as the reference does.
constexpr std::uint32_t kHalf2 = 1u << (2 * kWeightBits - 1);
inline std::uint8_t round2(std::uint32_t sum) {
  return static_cast<std::uint8_t>((sum + kHalf2) >> (2 * kWeightBits));
}

// The four products of two axes' weights, for the taps (a0,b0), (a1,b0), (a0,b1), (a1,b1).
struct Weights4 {
  std::uint32_t w00, w10, w01, w11;
};
inline Weights4 weights4(int wa, int wb) {
  const auto a1 = static_cast<std::uint32_t>(wa), a0 = kWeightOne - a1;
  const auto b1 = static_cast<std::uint32_t>(wb), b0 = kWeightOne - b1;
  return {a0 * b0, a1 * b0, a0 * b1, a1 * b1};
}

inline std::uint32_t blend4(const Weights4& w, const std::uint8_t* p00, const std::uint8_t* p10,
                            const std::uint8_t* p01, const std::uint8_t* p11, int c) {
  return w.w00 * p00[c] + w.w10 * p10[c] + w.w01 * p01[c] + w.w11 * p11[c];
}

// One covered pixel of scheme S from its taps (chunk index i), written to out[0..2]. Src is
// anything camera_pixel(src, j, k, x, y) finds pixels in: Sources, or render_tiles.cpp's tiled
// sources. Refocused: the plan was, so camera column u1 and row v1 have their own image taps.
template <Scheme S, bool Refocused, class Src>
inline void blend_pixel(const Src& src, const ChunkTaps& t, int i, std::uint8_t* out) {
  // The image taps of camera column u1 and camera row v1.
  const int* sb0 = Refocused ? t.sb0 : t.s0;
  const int* sb1 = Refocused ? t.sb1 : t.s1;
  const int* wsb = Refocused ? t.wsb : t.ws;
  const int* tb0 = Refocused ? t.tb0 : t.t0;
  const int* tb1 = Refocused ? t.tb1 : t.t1;
  const int* wtb = Refocused ? t.wtb : t.wt;
  if constexpr (S == Scheme::kNearest) {
    const std::uint8_t* p = camera_pixel(src, t.u0[i], t.v0[i], t.s0[i], t.t0[i]);
    out[0] = p[0];
    out[1] = p[1];
    out[2] = p[2];
  } else if constexpr (S == Scheme::kUVBilinear) {
    const Weights4 w = weights4(t.wu[i], t.wv[i]);
    const int xa = t.s0[i], ya = t.t0[i], xb = sb0[i], yb = tb0[i];
    const std::uint8_t* p00 = camera_pixel(src, t.u0[i], t.v0[i], xa, ya);
    const std::uint8_t* p10 = camera_pixel(src, t.u1[i], t.v0[i], xb, ya);
    const std::uint8_t* p01 = camera_pixel(src, t.u0[i], t.v1[i], xa, yb);
    const std::uint8_t* p11 = camera_pixel(src, t.u1[i], t.v1[i], xb, yb);
    for (int c = 0; c < 3; ++c) out[c] = round2(blend4(w, p00, p10, p01, p11, c));
  } else if constexpr (S == Scheme::kSTBilinear) {
    const Weights4 w = weights4(t.ws[i], t.wt[i]);
    const int j = t.u0[i], k = t.v0[i];
    const std::uint8_t* p00 = camera_pixel(src, j, k, t.s0[i], t.t0[i]);
    const std::uint8_t* p10 = camera_pixel(src, j, k, t.s1[i], t.t0[i]);
    const std::uint8_t* p01 = camera_pixel(src, j, k, t.s0[i], t.t1[i]);
    const std::uint8_t* p11 = camera_pixel(src, j, k, t.s1[i], t.t1[i]);
    for (int c = 0; c < 3; ++c) out[c] = round2(blend4(w, p00, p10, p01, p11, c));
  } else {
    // Quadrilinear: the (s,t) blend of each of the four images exactly, then the (u,v) blend of
    // those in 64 bits (at most 255 * 2^40).
    const Weights4 wuv = weights4(t.wu[i], t.wv[i]);
    const int js[2] = {t.u0[i], t.u1[i]}, ks[2] = {t.v0[i], t.v1[i]};
    const int s0[2] = {t.s0[i], sb0[i]}, s1[2] = {t.s1[i], sb1[i]}, ws[2] = {t.ws[i], wsb[i]};
    const int t0[2] = {t.t0[i], tb0[i]}, t1[2] = {t.t1[i], tb1[i]}, wt[2] = {t.wt[i], wtb[i]};
    const std::uint32_t w_uv[4] = {wuv.w00, wuv.w10, wuv.w01, wuv.w11};
    std::uint64_t sum[3] = {0, 0, 0};
    for (int corner = 0; corner < 4; ++corner) {
      const int a = corner & 1, b = corner >> 1;
      const int j = js[a], k = ks[b];
      const Weights4 wst = weights4(ws[a], wt[b]);
      const std::uint8_t* p00 = camera_pixel(src, j, k, s0[a], t0[b]);
      const std::uint8_t* p10 = camera_pixel(src, j, k, s1[a], t0[b]);
      const std::uint8_t* p01 = camera_pixel(src, j, k, s0[a], t1[b]);
      const std::uint8_t* p11 = camera_pixel(src, j, k, s1[a], t1[b]);
      for (int c = 0; c < 3; ++c)
        sum[c] += std::uint64_t{w_uv[corner]} * blend4(wst, p00, p10, p01, p11, c);
    }
    constexpr std::uint64_t kHalf4 = std::uint64_t{1} << (4 * kWeightBits - 1);
    for (int c = 0; c < 3; ++c)
      out[c] = static_cast<std::uint8_t>((sum[c] + kHalf4) >> (4 * kWeightBits));
  }
}

// The portable loop over pixels [begin, end) of a chunk whose taps are computed: each covered pixel
// blended, the others given the background. `row` is the chunk's first output pixel. The vector
// loops end here for the pixels they do not handle.
template <Scheme S, bool Refocused = false, class Src>
inline void blend_span(const Src& src, const ChunkTaps& t, int begin, int end, Rgb8 background,
                       std::uint8_t* row) {
  for (int i = begin; i < end; ++i) {
    std::uint8_t* p = row + 3 * i;
    if (t.inside[i]) {
      blend_pixel<S, Refocused>(src, t, i, p);
    } else {
      p[0] = background.r;
      p[1] = background.g;
      p[2] = background.b;
    }
  }
}

// The portable loop over one chunk of a row (pixels x0 .. x0+n-1, written from `row` on): its
// taps, then its pixels. The vector loops take it for refocused plans, whose cameras' samples
// their windows and gathers do not follow. render() runs it from loops_portable.cpp, the tiled
// render() with its own sources.
template <Scheme S, class Src>
inline void render_chunk(const FramePlan& plan, const RowForms& forms, int x0, int n, ChunkTaps& t,
                         const Src& src, Rgb8 background, std::uint8_t* row) {
  chunk_taps<S>(plan, forms, x0, n, t);
  if (plan.refocused) {
    blend_span<S, true>(src, t, 0, n, background, row);
  } else {
    blend_span<S>(src, t, 0, n, background, row);
  }
}

}  // namespace lf::detail::inline LF_RENDER_ISA
