// Internal to src/render: AVX-512 blends of sixteen pixels at a time (with VBMI's byte
// permutes), for render.cpp's AVX-512 loop. Like simd_avx2.h's, each computes exactly what
// blend.h's blend_pixel computes for the same taps, and returns false, writing nothing, for a
// group it does not handle; the caller then tries the eight-pixel code, then the portable code.
//
// The sixteen pixels must share their raster rows and lie within 42 pixels (128 bytes) of each
// other on them, which holds wherever the output is not minified by more than 2.6: their samples
// then come from one or two 64-byte loads per tap and byte permutes, without gathers.
#pragma once

#include <immintrin.h>

#include <algorithm>

#include "render/blend.h"

namespace lf::detail::avx512 {

#if defined(__clang__)
#define LF_AVX512_TARGET "avx512f,avx512bw,avx512vl,avx512dq,avx512vbmi"
#else
#define LF_AVX512_TARGET "avx512f,avx512bw,avx512vl,avx512dq,avx512vbmi,prefer-vector-width=512"
#endif
#define LF_AVX512 [[gnu::target(LF_AVX512_TARGET), gnu::always_inline]] inline

// (No lambdas in this file: they would not inherit the target attribute.)

constexpr __mmask16 kAll = 0xFFFF;
constexpr int kSpan = 41;  // the largest distance (pixels) within a group that the window holds

LF_AVX512 __m512i load16(const int* p) { return _mm512_loadu_si512(p); }

// Shifts (and, below, permutes) through their zero-masked forms: the plain ones pass an
// "undefined" vector that GCC 12 then warns may be used uninitialised.
LF_AVX512 __m512i shift_left(__m512i a, unsigned n) { return _mm512_maskz_slli_epi32(kAll, a, n); }
LF_AVX512 __m512i shift_right(__m512i a, unsigned n) { return _mm512_maskz_srli_epi32(kAll, a, n); }

LF_AVX512 __mmask16 same_as(const int* a, int i, int lane) {
  return _mm512_cmpeq_epi32_mask(load16(a + i), _mm512_set1_epi32(a[i + lane]));
}

// A key per lane that differs between lanes iff their (u,v) cells (four camera indices) differ:
// the first camera's index, times four, plus whether each axis has a second tap.
LF_AVX512 __m512i cell_key(const ChunkTaps& t, int cameras_u, int i) {
  const __m512i j0 = load16(t.u0 + i), k0 = load16(t.v0 + i);
  const __m512i first = _mm512_add_epi32(_mm512_mullo_epi32(k0, _mm512_set1_epi32(cameras_u)), j0);
  const __m512i two_u = _mm512_sub_epi32(load16(t.u1 + i), j0), two_v = _mm512_sub_epi32(load16(t.v1 + i), k0);
  return _mm512_add_epi32(shift_left(first, 2), _mm512_add_epi32(_mm512_add_epi32(two_u, two_u), two_v));
}

LF_AVX512 __mmask16 same_as_lane(__m512i key, int lane) {
  return _mm512_cmpeq_epi32_mask(key, _mm512_maskz_permutexvar_epi32(kAll, _mm512_set1_epi32(lane), key));
}

// A window of one raster row: where it starts in the image, each lane's sample offset in it (3 x
// the pixel's distance from the window's first pixel), and whether it needs 128 bytes (pixels more
// than 20 apart) or 64.
struct Window {
  bool usable = false;
  bool wide = false;
  std::size_t start = 0;
  __m512i offset;
};

LF_AVX512 Window row_window(const Sources& src, std::size_t image_bytes, const int* s, int row, int i) {
  Window w;
  const int low = std::min(s[i], s[i + 15]);
  const __m512i rel = _mm512_sub_epi32(load16(s + i), _mm512_set1_epi32(low));
  // Unsigned: lanes left of `low` fail too.
  if (_mm512_cmpgt_epu32_mask(rel, _mm512_set1_epi32(kSpan)) != 0) return w;
  w.wide = _mm512_cmpgt_epu32_mask(rel, _mm512_set1_epi32(20)) != 0;
  w.start = src.row_bytes * static_cast<std::size_t>(row) + 3 * static_cast<std::size_t>(low);
  if (w.start + (w.wide ? 128 : 64) > image_bytes) return w;
  w.offset = _mm512_add_epi32(rel, _mm512_add_epi32(rel, rel));
  w.usable = true;
  return w;
}

// The byte permutes' indices for channel c: each lane's sample offset plus c, plus 64 for lanes
// that read the second table (`second`).
LF_AVX512 void channel_indices(const Window& w, __mmask16 second, __m512i index[3]) {
  const __m512i base = _mm512_mask_add_epi32(w.offset, second, w.offset, _mm512_set1_epi32(64));
  for (int c = 0; c < 3; ++c) index[c] = _mm512_add_epi32(base, _mm512_set1_epi32(c));
}

// One tap's three channels, zero-extended to dwords, from a two-table byte permute: `lo` and `hi`
// are 64-byte loads (the window's two halves, or two images' windows).
LF_AVX512 void tap_channels(__m512i lo, __m512i hi, const __m512i index[3], __m512i x[3][4], int k) {
  for (int c = 0; c < 3; ++c) x[c][k] = _mm512_maskz_permutex2var_epi8(0x1111111111111111ull, lo, index[c], hi);
}

LF_AVX512 __m512i load_bytes(const std::uint8_t* p) { return _mm512_loadu_si512(p); }

// Channel c of each lane's sample from a window of `image`, zero-extended to a dword.
LF_AVX512 __m512i window_channel(const std::uint8_t* image, const Window& w, int c) {
  const __m512i lo = load_bytes(image + w.start), hi = w.wide ? load_bytes(image + w.start + 64) : lo;
  const __m512i index = _mm512_add_epi32(w.offset, _mm512_set1_epi32(c));
  return _mm512_maskz_permutex2var_epi8(0x1111111111111111ull, lo, index, hi);
}

// sum over four taps of w * sample, rounded: (sum + 2^19) >> 20.
LF_AVX512 __m512i blend_channel(const __m512i w[4], const __m512i x[4]) {
  __m512i sum = _mm512_mullo_epi32(w[0], x[0]);
  for (int k = 1; k < 4; ++k) sum = _mm512_add_epi32(sum, _mm512_mullo_epi32(w[k], x[k]));
  return shift_right(_mm512_add_epi32(sum, _mm512_set1_epi32(static_cast<int>(kHalf2))), 2 * kWeightBits);
}

// The four products of two axes' weights per lane, in blend.h's weights4 order.
LF_AVX512 void weights4x16(const int* wa, const int* wb, int i, __m512i w[4]) {
  const __m512i one = _mm512_set1_epi32(kWeightOne);
  const __m512i a1 = load16(wa + i), a0 = _mm512_sub_epi32(one, a1);
  const __m512i b1 = load16(wb + i), b0 = _mm512_sub_epi32(one, b1);
  w[0] = _mm512_mullo_epi32(a0, b0);
  w[1] = _mm512_mullo_epi32(a1, b0);
  w[2] = _mm512_mullo_epi32(a0, b1);
  w[3] = _mm512_mullo_epi32(a1, b1);
}

// Writes sixteen RGB pixels (48 bytes) from the low three bytes of each lane.
LF_AVX512 void store_rgb16(__m512i rgbx, std::uint8_t* out) {
  const __m512i pack = _mm512_set_epi8(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 62, 61, 60, 58, 57, 56, 54, 53,
                                       52, 50, 49, 48, 46, 45, 44, 42, 41, 40, 38, 37, 36, 34, 33, 32, 30, 29, 28, 26,
                                       25, 24, 22, 21, 20, 18, 17, 16, 14, 13, 12, 10, 9, 8, 6, 5, 4, 2, 1, 0);
  _mm512_mask_storeu_epi8(out, (1ull << 48) - 1, _mm512_maskz_permutexvar_epi8(~0ull, pack, rgbx));
}

LF_AVX512 __m512i blend_rgb(const __m512i w[4], const __m512i x[3][4]) {
  return _mm512_or_si512(blend_channel(w, x[0]), _mm512_or_si512(shift_left(blend_channel(w, x[1]), 8),
                                                                 shift_left(blend_channel(w, x[2]), 16)));
}

template <Scheme S>
LF_AVX512 bool blend16(const Sources& src, std::size_t image_bytes, const ChunkTaps& t, int i, std::uint8_t* out) {
  const __m512i inside = load16(t.coords.inside + i);
  if (_mm512_test_epi32_mask(inside, inside) != kAll) return false;
  const int U = src.cameras_u;
  if constexpr (S == Scheme::kNearest) {
    if (same_as(t.u0, i, 0) != kAll || same_as(t.v0, i, 0) != kAll || same_as(t.t0, i, 0) != kAll) return false;
    const Window w = row_window(src, image_bytes, t.s0, t.t0[i], i);
    if (!w.usable) return false;
    const std::uint8_t* image = src.images[t.v0[i] * U + t.u0[i]];
    const __m512i rgbx = _mm512_or_si512(
        window_channel(image, w, 0),
        _mm512_or_si512(shift_left(window_channel(image, w, 1), 8), shift_left(window_channel(image, w, 2), 16)));
    store_rgb16(rgbx, out);
    return true;
  } else if constexpr (S == Scheme::kUVBilinear) {
    // The same raster pixel in the four cameras of each lane's cell: the first lane's cell, or
    // the last lane's for lanes past a cell boundary.
    const __m512i key = cell_key(t, U, i);
    const __mmask16 first = same_as_lane(key, 0);
    if ((first | same_as_lane(key, 15)) != kAll || same_as(t.t0, i, 0) != kAll) return false;
    const Window w = row_window(src, image_bytes, t.s0, t.t0[i], i);
    if (!w.usable) return false;
    const bool two_cells = first != kAll;
    if (!two_cells && !w.wide) {
      // One cell, a 64-byte window: a permute from the windows of the two cameras of a row of
      // the cell gives both samples as a pair of words, which one multiply-add weighs along u.
      // Then b0 (a0 x00 + a1 x10) + b1 (a0 x01 + a1 x11): the same integer as blend.h's sum.
      const __m512i one = _mm512_set1_epi32(kWeightOne);
      const __m512i a1 = load16(t.wu + i), b1 = load16(t.wv + i);
      const __m512i a_pair = _mm512_or_si512(_mm512_sub_epi32(one, a1), shift_left(a1, 16));
      const __m512i b[2] = {_mm512_sub_epi32(one, b1), b1};
      const __m512i pair_offset = _mm512_or_si512(w.offset, shift_left(_mm512_add_epi32(w.offset, _mm512_set1_epi32(64)), 16));
      __m512i rgb = _mm512_setzero_si512();
      __m512i tables[2][2];
      for (int row = 0; row < 2; ++row) {
        const int k = row == 0 ? t.v0[i] : t.v1[i];
        tables[row][0] = load_bytes(src.images[k * U + t.u0[i]] + w.start);
        tables[row][1] = load_bytes(src.images[k * U + t.u1[i]] + w.start);
      }
      for (int c = 0; c < 3; ++c) {
        const __m512i index = _mm512_add_epi32(pair_offset, _mm512_set1_epi32(c | (c << 16)));
        __m512i sum = _mm512_setzero_si512();
        for (int row = 0; row < 2; ++row) {
          const __m512i pair = _mm512_maskz_permutex2var_epi8(0x5555555555555555ull, tables[row][0], index, tables[row][1]);
          sum = _mm512_add_epi32(sum, _mm512_mullo_epi32(b[row], _mm512_madd_epi16(pair, a_pair)));
        }
        const __m512i value =
            shift_right(_mm512_add_epi32(sum, _mm512_set1_epi32(static_cast<int>(kHalf2))), 2 * kWeightBits);
        rgb = _mm512_or_si512(rgb, shift_left(value, static_cast<unsigned>(8 * c)));
      }
      store_rgb16(rgb, out);
      return true;
    }
    // Past a cell boundary, each tap's permute reads its two cells' windows as its two tables.
    if (two_cells && w.wide) return false;
    __m512i index[3];
    channel_indices(w, static_cast<__mmask16>(~first), index);
    const int ja[2] = {t.u0[i], t.u1[i]}, ka[2] = {t.v0[i], t.v1[i]};
    const int jb[2] = {t.u0[i + 15], t.u1[i + 15]}, kb[2] = {t.v0[i + 15], t.v1[i + 15]};
    __m512i x[3][4];
    for (int k = 0; k < 4; ++k) {
      const std::uint8_t* a = src.images[ka[k >> 1] * U + ja[k & 1]] + w.start;
      const __m512i lo = load_bytes(a);
      const __m512i hi = two_cells ? load_bytes(src.images[kb[k >> 1] * U + jb[k & 1]] + w.start)
                                   : (w.wide ? load_bytes(a + 64) : lo);
      tap_channels(lo, hi, index, x, k);
    }
    __m512i weights[4];
    weights4x16(t.wu, t.wv, i, weights);
    store_rgb16(blend_rgb(weights, x), out);
    return true;
  } else if constexpr (S == Scheme::kSTBilinear) {
    // Four samples of one camera: columns s0, s1 of rows t0, t1.
    if (same_as(t.u0, i, 0) != kAll || same_as(t.v0, i, 0) != kAll || same_as(t.t0, i, 0) != kAll ||
        same_as(t.t1, i, 0) != kAll) {
      return false;
    }
    const Window w00 = row_window(src, image_bytes, t.s0, t.t0[i], i);
    const Window w10 = row_window(src, image_bytes, t.s1, t.t0[i], i);
    const Window w01 = row_window(src, image_bytes, t.s0, t.t1[i], i);
    const Window w11 = row_window(src, image_bytes, t.s1, t.t1[i], i);
    if (!w00.usable || !w10.usable || !w01.usable || !w11.usable) return false;
    const std::uint8_t* image = src.images[t.v0[i] * U + t.u0[i]];
    __m512i x[3][4];
    for (int c = 0; c < 3; ++c) {
      x[c][0] = window_channel(image, w00, c);
      x[c][1] = window_channel(image, w10, c);
      x[c][2] = window_channel(image, w01, c);
      x[c][3] = window_channel(image, w11, c);
    }
    __m512i weights[4];
    weights4x16(t.ws, t.wt, i, weights);
    store_rgb16(blend_rgb(weights, x), out);
    return true;
  } else {
    return false;
  }
}

#undef LF_AVX512

}  // namespace lf::detail::avx512
