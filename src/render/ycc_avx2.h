// Internal to src/render: ycc.h's conversions sixteen pixels at a time with AVX2, for the AVX2
// and AVX-512 loops (loops_avx2.cpp, loops_avx512.cpp). The same exact integer arithmetic as the
// portable form: each product pair of 16-bit samples and coefficients summed by one multiply-add
// (the green coefficient of luma, 0.587, is over 2^15 and is split in two halves), the 0.5 terms
// as shifts, so every byte is the portable one.
#pragma once

#include <immintrin.h>

#include <cstdint>

#include "render/isa_namespace.h"
#include "render/ycc.h"

#if !defined(__AVX2__)
#error "ycc_avx2.h needs a file compiled with -mavx2"
#endif

namespace lf::detail::inline LF_RENDER_ISA::avx2 {

#define LF_YCC_AVX2 [[gnu::always_inline]] inline

// Eight pixels' Y, Cb and Cr, one per 32-bit lane, in pixel order.
struct Ycc8 {
  __m256i y, cb, cr;
};

// Pixels p[0..7] (24 bytes; reads 28): lanes hold pixels 0-3 and 4-7, whose bytes the shuffles
// spread into 16-bit pairs (R,G), (B,G), (G,B) and 32-bit R and B.
LF_YCC_AVX2 Ycc8 ycc8(const std::uint8_t* p) {
  const __m256i px = _mm256_loadu2_m128i(reinterpret_cast<const __m128i*>(p + 12),
                                         reinterpret_cast<const __m128i*>(p));
  const __m256i rg = _mm256_shuffle_epi8(
      px, _mm256_setr_epi8(0, -1, 1, -1, 3, -1, 4, -1, 6, -1, 7, -1, 9, -1, 10, -1, 0, -1, 1, -1, 3,
                           -1, 4, -1, 6, -1, 7, -1, 9, -1, 10, -1));
  const __m256i bg = _mm256_shuffle_epi8(
      px, _mm256_setr_epi8(2, -1, 1, -1, 5, -1, 4, -1, 8, -1, 7, -1, 11, -1, 10, -1, 2, -1, 1, -1,
                           5, -1, 4, -1, 8, -1, 7, -1, 11, -1, 10, -1));
  const __m256i gb = _mm256_shuffle_epi8(
      px, _mm256_setr_epi8(1, -1, 2, -1, 4, -1, 5, -1, 7, -1, 8, -1, 10, -1, 11, -1, 1, -1, 2, -1,
                           4, -1, 5, -1, 7, -1, 8, -1, 10, -1, 11, -1));
  const __m256i r = _mm256_shuffle_epi8(
      px, _mm256_setr_epi8(0, -1, -1, -1, 3, -1, -1, -1, 6, -1, -1, -1, 9, -1, -1, -1, 0, -1, -1,
                           -1, 3, -1, -1, -1, 6, -1, -1, -1, 9, -1, -1, -1));
  const __m256i b = _mm256_shuffle_epi8(
      px, _mm256_setr_epi8(2, -1, -1, -1, 5, -1, -1, -1, 8, -1, -1, -1, 11, -1, -1, -1, 2, -1, -1,
                           -1, 5, -1, -1, -1, 8, -1, -1, -1, 11, -1, -1, -1));
  const auto pair = [](std::int32_t lo, std::int32_t hi) {
    return _mm256_set1_epi32(static_cast<std::int32_t>((static_cast<std::uint32_t>(hi) << 16) |
                                                       (static_cast<std::uint32_t>(lo) & 0xFFFF)));
  };
  constexpr std::int32_t kYGHalf = kYG / 2;
  static_assert(2 * kYGHalf == kYG);
  const __m256i y = _mm256_add_epi32(_mm256_add_epi32(_mm256_madd_epi16(rg, pair(kYR, kYGHalf)),
                                                      _mm256_madd_epi16(bg, pair(kYB, kYGHalf))),
                                     _mm256_set1_epi32(kHalfY));
  const __m256i cb = _mm256_add_epi32(
      _mm256_add_epi32(_mm256_madd_epi16(rg, pair(kCbR, kCbG)), _mm256_slli_epi32(b, 15)),
      _mm256_set1_epi32(kChromaBias));
  const __m256i cr = _mm256_add_epi32(
      _mm256_add_epi32(_mm256_madd_epi16(gb, pair(kCrG, kCrB)), _mm256_slli_epi32(r, 15)),
      _mm256_set1_epi32(kChromaBias));
  // Every sum is non-negative (the chroma bias outweighs the negative terms), so logical shifts.
  return {_mm256_srli_epi32(y, 16), _mm256_srli_epi32(cb, 16), _mm256_srli_epi32(cr, 16)};
}

// Sixteen 32-bit values (a: 0-7, b: 8-15), each 0..255, stored as bytes in order.
LF_YCC_AVX2 void store16(__m256i a, __m256i b, std::uint8_t* out) {
  const __m256i words = _mm256_permute4x64_epi64(_mm256_packus_epi32(a, b), 0xD8);
  _mm_storeu_si128(
      reinterpret_cast<__m128i*>(out),
      _mm_packus_epi16(_mm256_castsi256_si128(words), _mm256_extracti128_si256(words, 1)));
}

// Eight 32-bit values, each 0..255, stored as bytes in order.
LF_YCC_AVX2 void store8(__m256i a, std::uint8_t* out) {
  const __m128i words = _mm_packus_epi32(_mm256_castsi256_si128(a), _mm256_extracti128_si256(a, 1));
  _mm_storel_epi64(reinterpret_cast<__m128i*>(out), _mm_packus_epi16(words, words));
}

// The 4:2:0 chroma of sixteen columns of two rows: (a0, b0) row 0's pixels 0-7 and 8-15, (a1, b1)
// row 1's; eight samples, with h2v2_downsample's alternating bias.
LF_YCC_AVX2 __m256i downsample8(__m256i a0, __m256i b0, __m256i a1, __m256i b1) {
  // hadd pairs within 128-bit lanes: outputs 0, 1, 4, 5 | 2, 3, 6, 7.
  const __m256i sums = _mm256_hadd_epi32(_mm256_add_epi32(a0, a1), _mm256_add_epi32(b0, b1));
  const __m256i biased = _mm256_add_epi32(sums, _mm256_setr_epi32(1, 2, 1, 2, 1, 2, 1, 2));
  return _mm256_permutevar8x32_epi32(_mm256_srli_epi32(biased, 2),
                                     _mm256_setr_epi32(0, 1, 4, 5, 2, 3, 6, 7));
}

inline void ycc420_rows(const std::uint8_t* rgb0, const std::uint8_t* rgb1, int pixels,
                        std::uint8_t* y0, std::uint8_t* y1, std::uint8_t* cb, std::uint8_t* cr) {
  int x = 0;
  for (; x + 16 <= pixels; x += 16) {
    const Ycc8 a0 = ycc8(rgb0 + 3 * x), b0 = ycc8(rgb0 + 3 * x + 24);
    const Ycc8 a1 = ycc8(rgb1 + 3 * x), b1 = ycc8(rgb1 + 3 * x + 24);
    store16(a0.y, b0.y, y0 + x);
    store16(a1.y, b1.y, y1 + x);
    store8(downsample8(a0.cb, b0.cb, a1.cb, b1.cb), cb + x / 2);
    store8(downsample8(a0.cr, b0.cr, a1.cr, b1.cr), cr + x / 2);
  }
  ycc420_rows_from(rgb0, rgb1, pixels, x / 2, y0, y1, cb, cr);
}

inline void ycc444_row(const std::uint8_t* rgb, int pixels, std::uint8_t* y, std::uint8_t* cb,
                       std::uint8_t* cr) {
  int x = 0;
  for (; x + 16 <= pixels; x += 16) {
    const Ycc8 a = ycc8(rgb + 3 * x), b = ycc8(rgb + 3 * x + 24);
    store16(a.y, b.y, y + x);
    store16(a.cb, b.cb, cb + x);
    store16(a.cr, b.cr, cr + x);
  }
  ycc444_row_from(rgb, pixels, x, y, cb, cr);
}

#undef LF_YCC_AVX2

}  // namespace lf::detail::inline LF_RENDER_ISA::avx2
