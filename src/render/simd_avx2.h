// Internal to src/render: AVX2 blends of eight pixels at a time, for the AVX2 loops
// (loops_avx2.cpp) and the AVX-512 ones' fallback (loops_avx512.cpp); only files compiled with
// -mavx2 include it. Each computes exactly what blend.h's blend_pixel computes for the same taps
// (the arithmetic is exact integer arithmetic), and returns false, writing nothing, for a group it
// does not handle: pixels outside the slab, cameras that differ within the group, or samples too
// near an image's end for a four-byte load. The caller then blends those eight pixels one by one.
#pragma once

#include <immintrin.h>

#include <cstring>

#include "render/blend.h"
#include "render/isa_namespace.h"

#if !defined(__AVX2__)
#error "simd_avx2.h needs a file compiled with -mavx2"
#endif

namespace lf::detail::inline LF_RENDER_ISA::avx2 {

#define LF_AVX2 [[gnu::always_inline]] inline

LF_AVX2 __m256i load8(const int* p) { return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)); }

// True if every lane of `a` equals its first.
LF_AVX2 bool uniform(__m256i a) {
  const __m256i first = _mm256_permutevar8x32_epi32(a, _mm256_setzero_si256());
  return _mm256_movemask_epi8(_mm256_cmpeq_epi32(a, first)) == -1;
}

LF_AVX2 bool all_inside(const ChunkTaps& t, int i) {
  return _mm256_movemask_epi8(_mm256_cmpeq_epi32(load8(t.inside + i), _mm256_setzero_si256())) == 0;
}

// Channel c of each lane's RGBx dword, zero-extended: a byte shuffle picks byte c of each dword.
LF_AVX2 __m256i channel(__m256i rgbx, int c) {
  const __m256i pick = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(0x80808000u)),
                                        _mm256_setr_epi32(0, 4, 8, 12, 0, 4, 8, 12));
  return _mm256_shuffle_epi8(rgbx, _mm256_add_epi32(pick, _mm256_set1_epi32(c)));
}

// Sample x (byte offset into an image) of eight pixels, as RGBx dwords: four bytes from each
// offset. The caller has checked that every offset + 4 is within the image.
LF_AVX2 __m256i gather(const std::uint8_t* image, __m256i offset) {
  return _mm256_i32gather_epi32(reinterpret_cast<const int*>(image), offset, 1);
}

// sum over taps of w * sample, rounded: (sum + 2^19) >> 20, for one channel of four taps.
LF_AVX2 __m256i blend_channel(const __m256i w[4], const __m256i x[4]) {
  __m256i sum = _mm256_mullo_epi32(w[0], x[0]);
  for (int k = 1; k < 4; ++k) sum = _mm256_add_epi32(sum, _mm256_mullo_epi32(w[k], x[k]));
  return _mm256_srli_epi32(_mm256_add_epi32(sum, _mm256_set1_epi32(static_cast<int>(kHalf2))), 2 * kWeightBits);
}

// The three channels of four taps blended and packed as RGBx dwords; x[channel][tap].
LF_AVX2 __m256i blend_rgb(const __m256i w[4], const __m256i x[3][4]) {
  return _mm256_or_si256(blend_channel(w, x[0]), _mm256_or_si256(_mm256_slli_epi32(blend_channel(w, x[1]), 8),
                                                                 _mm256_slli_epi32(blend_channel(w, x[2]), 16)));
}

// The four products of two axes' weights per lane, in blend.h's weights4 order.
LF_AVX2 void weights4x8(const int* wa, const int* wb, int i, __m256i w[4]) {
  const __m256i one = _mm256_set1_epi32(kWeightOne);
  const __m256i a1 = load8(wa + i), a0 = _mm256_sub_epi32(one, a1);
  const __m256i b1 = load8(wb + i), b0 = _mm256_sub_epi32(one, b1);
  w[0] = _mm256_mullo_epi32(a0, b0);
  w[1] = _mm256_mullo_epi32(a1, b0);
  w[2] = _mm256_mullo_epi32(a0, b1);
  w[3] = _mm256_mullo_epi32(a1, b1);
}

// Writes eight RGB pixels (24 bytes) from the low three bytes of each lane.
LF_AVX2 void store_rgb8(__m256i rgbx, std::uint8_t* out) {
  const __m256i pack = _mm256_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1, 0, 1, 2, 4, 5, 6, 8,
                                        9, 10, 12, 13, 14, -1, -1, -1, -1);
  const __m256i packed = _mm256_shuffle_epi8(rgbx, pack);
  const __m128i lo = _mm256_castsi256_si128(packed), hi = _mm256_extracti128_si256(packed, 1);
  std::uint8_t bytes[16];
  _mm_storeu_si128(reinterpret_cast<__m128i*>(bytes), lo);
  std::memcpy(out, bytes, 12);
  _mm_storeu_si128(reinterpret_cast<__m128i*>(bytes), hi);
  std::memcpy(out + 12, bytes, 12);
}

// Byte offsets of raster pixels (s, t) of an image: t * row_bytes + 3 s.
LF_AVX2 __m256i offsets(const Sources& src, const int* s, const int* t, int i) {
  const __m256i x = load8(s + i);
  const __m256i row = _mm256_mullo_epi32(load8(t + i), _mm256_set1_epi32(static_cast<int>(src.row_bytes)));
  return _mm256_add_epi32(row, _mm256_add_epi32(x, _mm256_add_epi32(x, x)));
}

// True if every lane's four-byte load at `offset` stays within the image.
LF_AVX2 bool loadable(__m256i offset, std::size_t image_bytes) {
  const __m256i limit = _mm256_set1_epi32(static_cast<int>(image_bytes - 4));
  return _mm256_movemask_epi8(_mm256_cmpgt_epi32(offset, limit)) == 0;
}

// Eight pixels' samples from one raster row within a 16-byte window: the window's byte offset in
// the image and, per channel, the byte shuffle that zero-extends each lane's sample into a dword.
struct Window {
  bool usable = false;
  std::size_t start = 0;
  __m256i pick[3];
};

LF_AVX2 Window row_window(const Sources& src, const int* s, const int* t, int i) {
  Window w;
  const __m256i column = load8(s + i);
  if (!uniform(load8(t + i))) return w;
  const int low = s[i] < s[i + 7] ? s[i] : s[i + 7];
  const __m256i rel = _mm256_sub_epi32(column, _mm256_set1_epi32(low));
  // Every lane within pixels low .. low+4 (15 bytes); unsigned, so negative lanes fail too.
  if (_mm256_movemask_epi8(_mm256_cmpeq_epi32(_mm256_min_epu32(rel, _mm256_set1_epi32(4)), rel)) != -1) return w;
  w.start = src.row_bytes * static_cast<std::size_t>(t[i]) + 3 * static_cast<std::size_t>(low);
  if (w.start + 16 > src.image_bytes) return w;
  const __m256i byte0 = _mm256_or_si256(_mm256_add_epi32(rel, _mm256_add_epi32(rel, rel)),
                                        _mm256_set1_epi32(static_cast<int>(0x80808000u)));
  for (int c = 0; c < 3; ++c) w.pick[c] = _mm256_add_epi32(byte0, _mm256_set1_epi32(c));
  w.usable = true;
  return w;
}

// Lanes whose entry of `a` equals lane `lane`'s, as a dword mask.
LF_AVX2 __m256i same_as(const int* a, int i, int lane) {
  return _mm256_cmpeq_epi32(load8(a + i), _mm256_set1_epi32(a[i + lane]));
}

// Lanes whose four camera indices (the (u,v) cell) equal lane `lane`'s.
LF_AVX2 __m256i same_cell(const ChunkTaps& t, int i, int lane) {
  return _mm256_and_si256(_mm256_and_si256(same_as(t.u0, i, lane), same_as(t.u1, i, lane)),
                          _mm256_and_si256(same_as(t.v0, i, lane), same_as(t.v1, i, lane)));
}

// One tap's samples at `offset` for eight lanes: from image `a` where `from_a` is set, from `b`
// elsewhere; masked lanes read nothing, so `b` may be null when `from_a` is all set.
LF_AVX2 __m256i gather2(const std::uint8_t* a, const std::uint8_t* b, __m256i from_a, bool all_a, __m256i offset) {
  if (all_a) return gather(a, offset);
  const __m256i part = _mm256_mask_i32gather_epi32(_mm256_setzero_si256(), reinterpret_cast<const int*>(a), offset,
                                                   from_a, 1);
  return _mm256_mask_i32gather_epi32(part, reinterpret_cast<const int*>(b), offset,
                                     _mm256_xor_si256(from_a, _mm256_set1_epi32(-1)), 1);
}

template <Scheme S>
LF_AVX2 bool blend8(const Sources& src, const ChunkTaps& t, int i, std::uint8_t* out) {
  if (!all_inside(t, i)) return false;
  if constexpr (S == Scheme::kUVBilinear) {
    // The same raster pixel in the four cameras of each lane's cell. The group's cells are its
    // first lane's and its last lane's (a row crosses a cell boundary at most once in eight
    // pixels, except in extreme views): each tap is one gather, or two masked ones.
    const __m256i first = same_cell(t, i, 0);
    const bool one_cell = _mm256_movemask_epi8(first) == -1;
    if (!one_cell && _mm256_movemask_epi8(_mm256_or_si256(first, same_cell(t, i, 7))) != -1) return false;
    const int U = src.cameras_u;
    const std::uint8_t* const* img = src.images;
    const int a0 = t.v0[i] * U, a1 = t.v1[i] * U, b0 = t.v0[i + 7] * U, b1 = t.v1[i + 7] * U;
    const int aj0 = t.u0[i], aj1 = t.u1[i], bj0 = t.u0[i + 7], bj1 = t.u1[i + 7];
    const std::uint8_t* taps_a[4] = {img[a0 + aj0], img[a0 + aj1], img[a1 + aj0], img[a1 + aj1]};
    const std::uint8_t* taps_b[4] = {img[b0 + bj0], img[b0 + bj1], img[b1 + bj0], img[b1 + bj1]};
    __m256i x[3][4];
    const Window window = one_cell ? row_window(src, t.s0, t.t0, i) : Window{};
    if (window.usable) {
      // One raster row, within five pixels: a 16-byte load per tap and byte shuffles.
      for (int k = 0; k < 4; ++k) {
        const __m256i bytes =
            _mm256_broadcastsi128_si256(_mm_loadu_si128(reinterpret_cast<const __m128i*>(taps_a[k] + window.start)));
        for (int c = 0; c < 3; ++c) x[c][k] = _mm256_shuffle_epi8(bytes, window.pick[c]);
      }
    } else {
      const __m256i offset = offsets(src, t.s0, t.t0, i);
      if (!loadable(offset, src.image_bytes)) return false;
      for (int k = 0; k < 4; ++k) {
        const __m256i rgbx = gather2(taps_a[k], taps_b[k], first, one_cell, offset);
        for (int c = 0; c < 3; ++c) x[c][k] = channel(rgbx, c);
      }
    }
    __m256i w[4];
    weights4x8(t.wu, t.wv, i, w);
    store_rgb8(blend_rgb(w, x), out);
    return true;
  } else {
    return false;
  }
}

// Pixels [begin, end) of a chunk whose taps are computed: blend8 for each group of eight, the
// portable code for the groups it does not handle and the rest. Returns how many pixels blend8
// blended.
template <Scheme S>
inline int blend_span8(const Sources& src, const ChunkTaps& t, int begin, int end, Rgb8 background,
                       std::uint8_t* row) {
  int vector_pixels = 0;
  int i = begin;
  for (; i + 8 <= end; i += 8) {
    if (blend8<S>(src, t, i, row + 3 * i)) {
      vector_pixels += 8;
    } else {
      blend_span<S>(src, t, i, i + 8, background, row);
    }
  }
  blend_span<S>(src, t, i, end, background, row);
  return vector_pixels;
}

#undef LF_AVX2

}  // namespace lf::detail::inline LF_RENDER_ISA::avx2
