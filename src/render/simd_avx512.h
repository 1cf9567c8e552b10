// Internal to src/render: AVX-512 blends of sixteen pixels at a time (with VBMI's byte
// permutes), for the AVX-512 loops (loops_avx512.cpp, the only file compiled with the flags this
// needs). Like simd_avx2.h's, each computes exactly what
// blend.h's blend_pixel computes for the same taps, and returns false, writing nothing, for a
// group it does not handle; the caller then tries the eight-pixel code, then the portable code.
//
// The sixteen pixels must share their raster rows and lie within 42 pixels (128 bytes) of each
// other on them, which holds wherever the output is not minified by more than 2.6: their samples
// then come from one or two 64-byte loads per tap and byte permutes, without gathers.
#pragma once

#include <immintrin.h>

#include "render/blend.h"
#include "render/isa_namespace.h"
#include "render/simd_avx2.h"

#if !defined(__AVX512F__) || !defined(__AVX512BW__) || !defined(__AVX512VL__) || \
    !defined(__AVX512DQ__) || !defined(__AVX512VBMI__)
#error "simd_avx512.h needs a file compiled with -mavx512{f,bw,vl,dq,vbmi}"
#endif

namespace lf::detail::inline LF_RENDER_ISA::avx512 {

#define LF_AVX512 [[gnu::always_inline]] inline

constexpr __mmask16 kAll = 0xFFFF;
constexpr int kSpan = 41;  // the largest distance (pixels) within a group that the window holds

LF_AVX512 __m512i load16(const int* p) {
  return _mm512_loadu_si512(p);
}

// Shifts (and, below, permutes) through their zero-masked forms: the plain ones pass an
// "undefined" vector that GCC 12 then warns may be used uninitialised.
LF_AVX512 __m512i shift_left(__m512i a, unsigned n) {
  return _mm512_maskz_slli_epi32(kAll, a, n);
}
LF_AVX512 __m512i shift_right(__m512i a, unsigned n) {
  return _mm512_maskz_srli_epi32(kAll, a, n);
}

LF_AVX512 __mmask16 same_as(const int* a, int i, int lane) {
  return _mm512_cmpeq_epi32_mask(load16(a + i), _mm512_set1_epi32(a[i + lane]));
}

// A key per lane that differs between lanes iff their (u,v) cells (four camera indices) differ:
// the first camera's index, times four, plus whether each axis has a second tap.
LF_AVX512 __m512i cell_key(const ChunkTaps& t, int cameras_u, int i) {
  const __m512i j0 = load16(t.u0 + i), k0 = load16(t.v0 + i);
  const __m512i first = _mm512_add_epi32(_mm512_mullo_epi32(k0, _mm512_set1_epi32(cameras_u)), j0);
  const __m512i two_u = _mm512_sub_epi32(load16(t.u1 + i), j0),
                two_v = _mm512_sub_epi32(load16(t.v1 + i), k0);
  return _mm512_add_epi32(shift_left(first, 2),
                          _mm512_add_epi32(_mm512_add_epi32(two_u, two_u), two_v));
}

LF_AVX512 __mmask16 same_as_lane(__m512i key, int lane) {
  return _mm512_cmpeq_epi32_mask(
      key, _mm512_maskz_permutexvar_epi32(kAll, _mm512_set1_epi32(lane), key));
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

LF_AVX512 Window row_window(const Sources& src, const int* s, int row, int i) {
  Window w;
  const int low = s[i] < s[i + 15] ? s[i] : s[i + 15];
  const __m512i rel = _mm512_sub_epi32(load16(s + i), _mm512_set1_epi32(low));
  // Unsigned: lanes left of `low` fail too.
  if (_mm512_cmpgt_epu32_mask(rel, _mm512_set1_epi32(kSpan)) != 0) return w;
  w.wide = _mm512_cmpgt_epu32_mask(rel, _mm512_set1_epi32(20)) != 0;
  w.start = src.row_bytes * static_cast<std::size_t>(row) + 3 * static_cast<std::size_t>(low);
  if (w.start + (w.wide ? 128 : 64) > src.image_bytes) return w;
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
LF_AVX512 void tap_channels(__m512i lo, __m512i hi, const __m512i index[3], __m512i x[3][4],
                            int k) {
  for (int c = 0; c < 3; ++c)
    x[c][k] = _mm512_maskz_permutex2var_epi8(0x1111111111111111ull, lo, index[c], hi);
}

LF_AVX512 __m512i load_bytes(const std::uint8_t* p) {
  return _mm512_loadu_si512(p);
}

// sum over four taps of w * sample (at most 255 x 2^20); pack_rgb rounds it: (sum + 2^19) >> 20.
LF_AVX512 __m512i weighted_sum(const __m512i w[4], const __m512i x[4]) {
  __m512i sum = _mm512_mullo_epi32(w[0], x[0]);
  for (int k = 1; k < 4; ++k) sum = _mm512_add_epi32(sum, _mm512_mullo_epi32(w[k], x[k]));
  return sum;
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
  const __m512i pack = _mm512_set_epi8(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 62, 61, 60,
                                       58, 57, 56, 54, 53, 52, 50, 49, 48, 46, 45, 44, 42, 41, 40,
                                       38, 37, 36, 34, 33, 32, 30, 29, 28, 26, 25, 24, 22, 21, 20,
                                       18, 17, 16, 14, 13, 12, 10, 9, 8, 6, 5, 4, 2, 1, 0);
  _mm512_mask_storeu_epi8(out, (1ull << 48) - 1, _mm512_maskz_permutexvar_epi8(~0ull, pack, rgbx));
}

// Three channels' rounded sums (each sum + 2^19 below 2^28) as one pixel per lane, channel c in
// byte c: ((sum_c + 2^19) >> 20) << 8c, as (sum_c + 2^19) >> (20 - 8c) masked to byte c, the
// mask and the or in one ternary-logic operation.
LF_AVX512 __m512i pack_rgb(__m512i sum0, __m512i sum1, __m512i sum2) {
  const __m512i half = _mm512_set1_epi32(static_cast<int>(kHalf2));
  constexpr int kOrMasked = 0xF8;  // a | (b & c)
  const __m512i r = shift_right(_mm512_add_epi32(sum0, half), 2 * kWeightBits);
  const __m512i rg =
      _mm512_ternarylogic_epi32(r, shift_right(_mm512_add_epi32(sum1, half), 2 * kWeightBits - 8),
                                _mm512_set1_epi32(0xFF00), kOrMasked);
  return _mm512_ternarylogic_epi32(rg,
                                   shift_right(_mm512_add_epi32(sum2, half), 2 * kWeightBits - 16),
                                   _mm512_set1_epi32(0xFF0000), kOrMasked);
}

LF_AVX512 __m512i blend_rgb(const __m512i w[4], const __m512i x[3][4]) {
  return pack_rgb(weighted_sum(w, x[0]), weighted_sum(w, x[1]), weighted_sum(w, x[2]));
}

// The (s,t) taps' windows: rows t0 and t1 shared by the group, columns s0 and s1 within one window
// of each row.
struct CellWindows {
  bool usable = false;
  bool wide = false;
  std::size_t start0 = 0, start1 = 0;  // rows t0 and t1
  __m512i index0[3], index1[3];        // columns s0 and s1, per channel
};

LF_AVX512 CellWindows cell_windows(const Sources& src, const ChunkTaps& t, int i) {
  CellWindows w;
  if (same_as(t.t0, i, 0) != kAll || same_as(t.t1, i, 0) != kAll) return w;
  const int low = t.s0[i] < t.s0[i + 15] ? t.s0[i] : t.s0[i + 15];
  const __m512i rel0 = _mm512_sub_epi32(load16(t.s0 + i), _mm512_set1_epi32(low));
  const __m512i rel1 = _mm512_sub_epi32(load16(t.s1 + i), _mm512_set1_epi32(low));
  const __m512i span = _mm512_set1_epi32(kSpan);
  if ((_mm512_cmpgt_epu32_mask(rel0, span) | _mm512_cmpgt_epu32_mask(rel1, span)) != 0) return w;
  w.wide = _mm512_cmpgt_epu32_mask(rel1, _mm512_set1_epi32(20)) != 0;
  const std::size_t bytes = w.wide ? 128 : 64;
  w.start0 = src.row_bytes * static_cast<std::size_t>(t.t0[i]) + 3 * static_cast<std::size_t>(low);
  w.start1 = src.row_bytes * static_cast<std::size_t>(t.t1[i]) + 3 * static_cast<std::size_t>(low);
  if (w.start0 + bytes > src.image_bytes || w.start1 + bytes > src.image_bytes) return w;
  for (int c = 0; c < 3; ++c) {
    w.index0[c] = _mm512_add_epi32(_mm512_add_epi32(rel0, _mm512_add_epi32(rel0, rel0)),
                                   _mm512_set1_epi32(c));
    w.index1[c] = _mm512_add_epi32(_mm512_add_epi32(rel1, _mm512_add_epi32(rel1, rel1)),
                                   _mm512_set1_epi32(c));
  }
  w.usable = true;
  return w;
}

// One image's four (s,t) samples, x[channel][tap] in blend.h's order (s0,t0), (s1,t0), (s0,t1),
// (s1,t1). Lanes in `second` read image `b` instead of `a` (past a cell boundary): then each
// permute's two tables are the two images' 64-byte windows.
LF_AVX512 void st_samples(const std::uint8_t* a, const std::uint8_t* b, __mmask16 second,
                          const CellWindows& w, __m512i x[3][4]) {
  const bool two = second != 0;
  const __m512i lo0 = load_bytes(a + w.start0), lo1 = load_bytes(a + w.start1);
  const __m512i hi0 =
      two ? load_bytes(b + w.start0) : (w.wide ? load_bytes(a + w.start0 + 64) : lo0);
  const __m512i hi1 =
      two ? load_bytes(b + w.start1) : (w.wide ? load_bytes(a + w.start1 + 64) : lo1);
  const __m512i to_b = _mm512_set1_epi32(64);
  constexpr __mmask64 kByte0 = 0x1111111111111111ull;
  for (int c = 0; c < 3; ++c) {
    const __m512i i0 = _mm512_mask_add_epi32(w.index0[c], second, w.index0[c], to_b);
    const __m512i i1 = _mm512_mask_add_epi32(w.index1[c], second, w.index1[c], to_b);
    x[c][0] = _mm512_maskz_permutex2var_epi8(kByte0, lo0, i0, hi0);
    x[c][1] = _mm512_maskz_permutex2var_epi8(kByte0, lo0, i1, hi0);
    x[c][2] = _mm512_maskz_permutex2var_epi8(kByte0, lo1, i0, hi1);
    x[c][3] = _mm512_maskz_permutex2var_epi8(kByte0, lo1, i1, hi1);
  }
}

template <Scheme S>
LF_AVX512 bool blend16(const Sources& src, const ChunkTaps& t, int i, std::uint8_t* out) {
  const __m512i inside = load16(t.inside + i);
  if (_mm512_test_epi32_mask(inside, inside) != kAll) return false;
  const int U = src.cameras_u;
  if constexpr (S == Scheme::kNearest) {
    // One sample per pixel, from the first lane's camera or (past a boundary) the last lane's:
    // one byte permute of the window(s) gives the 48 output bytes directly.
    const __m512i camera = _mm512_add_epi32(
        _mm512_mullo_epi32(load16(t.v0 + i), _mm512_set1_epi32(U)), load16(t.u0 + i));
    const __mmask16 first = same_as_lane(camera, 0);
    if ((first | same_as_lane(camera, 15)) != kAll || same_as(t.t0, i, 0) != kAll) return false;
    const Window w = row_window(src, t.s0, t.t0[i], i);
    if (!w.usable || (first != kAll && w.wide)) return false;
    const std::uint8_t* a = src.images[t.v0[i] * U + t.u0[i]] + w.start;
    const __m512i lo = load_bytes(a);
    const __m512i hi = first != kAll
                           ? load_bytes(src.images[t.v0[i + 15] * U + t.u0[i + 15]] + w.start)
                           : (w.wide ? load_bytes(a + 64) : lo);
    const __m512i offset = _mm512_mask_add_epi32(w.offset, static_cast<__mmask16>(~first), w.offset,
                                                 _mm512_set1_epi32(64));
    // Output byte 3p + c takes byte offset_p + c: spread each lane's offset over its three bytes.
    const __m512i spread = _mm512_set_epi8(
        0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 60, 60, 60, 56, 56, 56, 52, 52, 52, 48, 48,
        48, 44, 44, 44, 40, 40, 40, 36, 36, 36, 32, 32, 32, 28, 28, 28, 24, 24, 24, 20, 20, 20, 16,
        16, 16, 12, 12, 12, 8, 8, 8, 4, 4, 4, 0, 0, 0);
    const __m512i channel_of =
        _mm512_set_epi8(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 1, 0, 2, 1, 0, 2, 1, 0,
                        2, 1, 0, 2, 1, 0, 2, 1, 0, 2, 1, 0, 2, 1, 0, 2, 1, 0, 2, 1, 0, 2, 1, 0, 2,
                        1, 0, 2, 1, 0, 2, 1, 0, 2, 1, 0, 2, 1, 0);
    const __m512i index =
        _mm512_add_epi8(_mm512_maskz_permutexvar_epi8(~0ull, spread, offset), channel_of);
    _mm512_mask_storeu_epi8(out, (1ull << 48) - 1,
                            _mm512_maskz_permutex2var_epi8(~0ull, lo, index, hi));
    return true;
  } else if constexpr (S == Scheme::kUVBilinear) {
    // The same raster pixel in the four cameras of each lane's cell: the first lane's cell, or
    // the last lane's for lanes past a cell boundary.
    const __m512i key = cell_key(t, U, i);
    const __mmask16 first = same_as_lane(key, 0);
    if ((first | same_as_lane(key, 15)) != kAll || same_as(t.t0, i, 0) != kAll) return false;
    const Window w = row_window(src, t.s0, t.t0[i], i);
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
      const __m512i pair_offset = _mm512_or_si512(
          w.offset, shift_left(_mm512_add_epi32(w.offset, _mm512_set1_epi32(64)), 16));
      __m512i tables[2][2];
      for (int row = 0; row < 2; ++row) {
        const int k = row == 0 ? t.v0[i] : t.v1[i];
        tables[row][0] = load_bytes(src.images[k * U + t.u0[i]] + w.start);
        tables[row][1] = load_bytes(src.images[k * U + t.u1[i]] + w.start);
      }
      __m512i sum[3];
      for (int c = 0; c < 3; ++c) {
        const __m512i index = _mm512_add_epi32(pair_offset, _mm512_set1_epi32(c | (c << 16)));
        __m512i rows[2];
        for (int row = 0; row < 2; ++row) {
          const __m512i pair = _mm512_maskz_permutex2var_epi8(0x5555555555555555ull, tables[row][0],
                                                              index, tables[row][1]);
          rows[row] = _mm512_mullo_epi32(b[row], _mm512_madd_epi16(pair, a_pair));
        }
        sum[c] = _mm512_add_epi32(rows[0], rows[1]);
      }
      store_rgb16(pack_rgb(sum[0], sum[1], sum[2]), out);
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
    // Four samples of one camera: columns s0, s1 of rows t0, t1; the first lane's camera, or the
    // last lane's for lanes past a cell boundary.
    const __m512i camera = _mm512_add_epi32(
        _mm512_mullo_epi32(load16(t.v0 + i), _mm512_set1_epi32(U)), load16(t.u0 + i));
    const __mmask16 first = same_as_lane(camera, 0);
    if ((first | same_as_lane(camera, 15)) != kAll) return false;
    const CellWindows w = cell_windows(src, t, i);
    if (!w.usable || (first != kAll && w.wide)) return false;
    __m512i x[3][4], weights[4];
    st_samples(src.images[t.v0[i] * U + t.u0[i]], src.images[t.v0[i + 15] * U + t.u0[i + 15]],
               static_cast<__mmask16>(~first), w, x);
    weights4x16(t.ws, t.wt, i, weights);
    store_rgb16(blend_rgb(weights, x), out);
    return true;
  } else {
    // Quadrilinear: the (s,t) blend of each of the cell's four cameras exactly in 32 bits, then the
    // (u,v) blend of those in 64 (at most 255 x 2^40), as blend.h does.
    const __m512i key = cell_key(t, U, i);
    const __mmask16 first = same_as_lane(key, 0);
    if ((first | same_as_lane(key, 15)) != kAll) return false;
    const CellWindows w = cell_windows(src, t, i);
    if (!w.usable || (first != kAll && w.wide)) return false;
    __m512i w_st[4], w_uv[4], st[4][3];
    weights4x16(t.ws, t.wt, i, w_st);
    weights4x16(t.wu, t.wv, i, w_uv);
    const int ja[2] = {t.u0[i], t.u1[i]}, ka[2] = {t.v0[i], t.v1[i]};
    const int jb[2] = {t.u0[i + 15], t.u1[i + 15]}, kb[2] = {t.v0[i + 15], t.v1[i + 15]};
    for (int corner = 0; corner < 4; ++corner) {
      __m512i x[3][4];
      st_samples(src.images[ka[corner >> 1] * U + ja[corner & 1]],
                 src.images[kb[corner >> 1] * U + jb[corner & 1]], static_cast<__mmask16>(~first),
                 w, x);
      for (int c = 0; c < 3; ++c) st[corner][c] = weighted_sum(w_st, x[c]);
    }
    const __m512i half =
        _mm512_set1_epi64(static_cast<long long>(std::uint64_t{1} << (4 * kWeightBits - 1)));
    __m512i rgb = _mm512_setzero_si512();
    for (int c = 0; c < 3; ++c) {
      // Even and odd dword lanes as 64-bit products, summed, rounded, and put back together.
      __m512i even = half, odd = half;
      for (int corner = 0; corner < 4; ++corner) {
        even = _mm512_add_epi64(even, _mm512_maskz_mul_epu32(0xFF, w_uv[corner], st[corner][c]));
        odd = _mm512_add_epi64(
            odd, _mm512_maskz_mul_epu32(0xFF, _mm512_maskz_srli_epi64(0xFF, w_uv[corner], 32),
                                        _mm512_maskz_srli_epi64(0xFF, st[corner][c], 32)));
      }
      const __m512i value = _mm512_or_si512(
          _mm512_maskz_srli_epi64(0xFF, even, 4 * kWeightBits),
          _mm512_maskz_slli_epi64(0xFF, _mm512_maskz_srli_epi64(0xFF, odd, 4 * kWeightBits), 32));
      rgb = _mm512_or_si512(rgb, shift_left(value, static_cast<unsigned>(8 * c)));
    }
    store_rgb16(rgb, out);
    return true;
  }
}

// Pixels [begin, end) of a chunk whose taps are computed: blend16 for each group of sixteen, the
// AVX2 code for the groups it does not handle and the rest. Returns how many pixels blend16
// blended.
template <Scheme S>
inline int blend_span16(const Sources& src, const ChunkTaps& t, int begin, int end, Rgb8 background,
                        std::uint8_t* row) {
  int vector_pixels = 0;
  int i = begin;
  for (; i + 16 <= end; i += 16) {
    if (blend16<S>(src, t, i, row + 3 * i)) {
      vector_pixels += 16;
    } else {
      avx2::blend_span8<S>(src, t, i, i + 16, background, row);
    }
  }
  avx2::blend_span8<S>(src, t, i, end, background, row);
  return vector_pixels;
}

#undef LF_AVX512

}  // namespace lf::detail::inline LF_RENDER_ISA::avx512
