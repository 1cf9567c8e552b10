// Internal to src/render: AVX2 blends of eight pixels at a time, every scheme, for the AVX2 loops
// (loops_avx2.cpp) and the AVX-512 ones' fallback (loops_avx512.cpp); only files compiled with
// -mavx2 include it. Each computes exactly what blend.h's blend_pixel computes for the same taps
// (the arithmetic is exact integer arithmetic), and returns false, writing nothing, for a group it
// does not handle; the caller then blends those eight pixels one by one.
//
// The fast path reads each half of the group (lanes 0-3 and 4-7: the two 128-bit lanes, which byte
// shuffles do not cross) from one 16-byte window per camera row: the half's pixels must share
// their raster rows and lie within five pixels of each other, which holds wherever the output is
// not minified by more than 4/3, and read one camera (or (u,v) cell), or two where the half crosses
// a camera boundary. Groups that do not qualify take gathers (nearest, uv- and st-bilinear) or the
// portable code.
#pragma once

#include <immintrin.h>

#include <cstddef>
#include <cstdint>

#include "render/blend.h"
#include "render/isa_namespace.h"

#if !defined(__AVX2__)
#error "simd_avx2.h needs a file compiled with -mavx2"
#endif

namespace lf::detail::inline LF_RENDER_ISA::avx2 {

#define LF_AVX2 [[gnu::always_inline]] inline

LF_AVX2 __m256i load8(const int* p) {
  return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
}

LF_AVX2 bool all_lanes(__m256i mask) {
  return _mm256_movemask_epi8(mask) == -1;
}
LF_AVX2 bool any_lane(__m256i mask) {
  return _mm256_movemask_epi8(mask) != 0;
}

LF_AVX2 bool all_inside(const ChunkTaps& t, int i) {
  return !any_lane(_mm256_cmpeq_epi32(load8(t.inside + i), _mm256_setzero_si256()));
}

// Lane `lane`'s value in every lane.
LF_AVX2 __m256i broadcast(__m256i a, int lane) {
  return _mm256_permutevar8x32_epi32(a, _mm256_set1_epi32(lane));
}

// Per half: its first lane's value (lanes 0 and 4), its last lane's (3 and 7), its smallest.
LF_AVX2 __m256i first_of_half(__m256i a) {
  return _mm256_shuffle_epi32(a, 0x00);
}
LF_AVX2 __m256i last_of_half(__m256i a) {
  return _mm256_shuffle_epi32(a, 0xFF);
}
LF_AVX2 __m256i min_of_half(__m256i a) {
  const __m256i pairs = _mm256_min_epi32(a, _mm256_shuffle_epi32(a, 0xB1));  // lanes 1 0 3 2
  return _mm256_min_epi32(pairs, _mm256_shuffle_epi32(pairs, 0x4E));         // lanes 2 3 0 1
}
LF_AVX2 bool uniform_halves(__m256i a) {
  return all_lanes(_mm256_cmpeq_epi32(a, first_of_half(a)));
}

// Which image each camera tap of a lane is read from: the camera (nearest, st-bilinear) or the
// (u,v) cell (uv-bilinear, quadrilinear) of a key per lane, compared between lanes.
LF_AVX2 __m256i camera_key(const ChunkTaps& t, int cameras_u, int i) {
  return _mm256_add_epi32(_mm256_mullo_epi32(load8(t.v0 + i), _mm256_set1_epi32(cameras_u)),
                          load8(t.u0 + i));
}
// The first camera's index, times four, plus whether each axis has a second tap: lanes have equal
// keys iff they have the same four cameras.
LF_AVX2 __m256i cell_key(const ChunkTaps& t, int cameras_u, int i) {
  const __m256i two_u = _mm256_sub_epi32(load8(t.u1 + i), load8(t.u0 + i));
  const __m256i two_v = _mm256_sub_epi32(load8(t.v1 + i), load8(t.v0 + i));
  return _mm256_add_epi32(_mm256_slli_epi32(camera_key(t, cameras_u, i), 2),
                          _mm256_add_epi32(_mm256_add_epi32(two_u, two_u), two_v));
}

// The image of corner `corner` (blend.h's order: u0v0, u1v0, u0v1, u1v1) of lane `lane`'s cell; a
// nearest (u,v) scheme has corner 0 only.
LF_AVX2 const std::uint8_t* corner_image(const Sources& src, const ChunkTaps& t, int lane,
                                         int corner) {
  const int j = (corner & 1) != 0 ? t.u1[lane] : t.u0[lane];
  const int k = (corner & 2) != 0 ? t.v1[lane] : t.v0[lane];
  return src.images[k * src.cameras_u + j];
}

// ---- The fast path: a 16-byte window per half and camera row ----

// Per half of the group, the camera (or cell) its lanes read: its first lane's (a) or, for lanes
// past a camera boundary, its last lane's (b).
struct HalfCameras {
  bool usable = false;  // every lane reads its half's a or b
  bool two = false;     // some lane reads b
  __m256i from_b{};     // those lanes, as a dword mask
};

LF_AVX2 HalfCameras half_cameras(__m256i key) {
  HalfCameras h;
  const __m256i as_first = _mm256_cmpeq_epi32(key, first_of_half(key));
  h.usable = all_lanes(_mm256_or_si256(as_first, _mm256_cmpeq_epi32(key, last_of_half(key))));
  h.from_b = _mm256_xor_si256(as_first, _mm256_set1_epi32(-1));
  h.two = any_lane(h.from_b);
  return h;
}

// Per half, where its 16-byte windows start in the images (rows t0 and t1, from the half's first
// column), and per lane the byte offsets of its samples in them (columns s0 and s1).
struct Windows {
  bool usable = false;
  std::size_t start0[2] = {0, 0}, start1[2] = {0, 0};
  __m256i offset0{}, offset1{};
};

template <bool LinearSt>
LF_AVX2 Windows windows(const Sources& src, const ChunkTaps& t, int i) {
  Windows w;
  if (!uniform_halves(load8(t.t0 + i))) return w;
  if (LinearSt && !uniform_halves(load8(t.t1 + i))) return w;
  const __m256i s0 = load8(t.s0 + i);
  const __m256i low = min_of_half(s0);
  const __m256i rel0 = _mm256_sub_epi32(s0, low);
  const __m256i rel1 = LinearSt ? _mm256_sub_epi32(load8(t.s1 + i), low) : rel0;
  // Five pixels, 15 bytes (s1 >= s0, so rel1 >= rel0 >= 0).
  if (any_lane(_mm256_cmpgt_epi32(rel1, _mm256_set1_epi32(4)))) return w;
  const int first_column[2] = {_mm256_cvtsi256_si32(low), _mm256_extract_epi32(low, 4)};
  for (int h = 0; h < 2; ++h) {
    const std::size_t column_bytes = 3 * static_cast<std::size_t>(first_column[h]);
    w.start0[h] = src.row_bytes * static_cast<std::size_t>(t.t0[i + 4 * h]) + column_bytes;
    w.start1[h] = LinearSt
                      ? src.row_bytes * static_cast<std::size_t>(t.t1[i + 4 * h]) + column_bytes
                      : w.start0[h];
    if (w.start0[h] + 16 > src.image_bytes || w.start1[h] + 16 > src.image_bytes) return w;
  }
  w.offset0 = _mm256_add_epi32(rel0, _mm256_add_epi32(rel0, rel0));
  w.offset1 = _mm256_add_epi32(rel1, _mm256_add_epi32(rel1, rel1));
  w.usable = true;
  return w;
}

// One camera row's windows for the group: in each half's image a, and b when some lane reads it.
struct RowBytes {
  __m256i a, b;
};

LF_AVX2 __m256i load_halves(const std::uint8_t* half0, const std::uint8_t* half1) {
  return _mm256_inserti128_si256(
      _mm256_castsi128_si256(_mm_loadu_si128(reinterpret_cast<const __m128i*>(half0))),
      _mm_loadu_si128(reinterpret_cast<const __m128i*>(half1)), 1);
}

// Corner `corner`'s windows starting at `start` (per half), for the cameras `cameras` says.
LF_AVX2 RowBytes row_bytes(const Sources& src, const ChunkTaps& t, int i, int corner,
                           const std::size_t start[2], const HalfCameras& cameras) {
  RowBytes r;
  r.a = load_halves(corner_image(src, t, i, corner) + start[0],
                    corner_image(src, t, i + 4, corner) + start[1]);
  r.b = cameras.two ? load_halves(corner_image(src, t, i + 3, corner) + start[0],
                                  corner_image(src, t, i + 7, corner) + start[1])
                    : r.a;
  return r;
}

// The bytes a byte shuffle with `index` picks for each lane from its half's window in its image.
LF_AVX2 __m256i pick(const RowBytes& r, __m256i index, const HalfCameras& cameras) {
  const __m256i from_a = _mm256_shuffle_epi8(r.a, index);
  return cameras.two ? _mm256_blendv_epi8(from_a, _mm256_shuffle_epi8(r.b, index), cameras.from_b)
                     : from_a;
}

// Shuffle indices: byte offset + c into each dword's low byte, the rest zero (the sample
// zero-extended), or into the low bytes of its two words (a pair of samples, for
// _mm256_madd_epi16).
LF_AVX2 __m256i sample_index(__m256i offset, int c) {
  return _mm256_or_si256(_mm256_add_epi32(offset, _mm256_set1_epi32(c)),
                         _mm256_set1_epi32(static_cast<int>(0x80808000u)));
}
LF_AVX2 __m256i pair_index(__m256i offset0, __m256i offset1, int c) {
  const __m256i channel = _mm256_set1_epi32(c);
  const __m256i words = _mm256_or_si256(_mm256_add_epi32(offset0, channel),
                                        _mm256_slli_epi32(_mm256_add_epi32(offset1, channel), 16));
  return _mm256_or_si256(words, _mm256_set1_epi32(static_cast<int>(0x80008000u)));
}

// Two weights per lane as a pair of words, (kWeightOne - w, w), for _mm256_madd_epi16: samples
// (at most 255) times weights (at most 2^10) summed in pairs stay far below 2^31.
LF_AVX2 __m256i weight_pair(const int* w, int i) {
  const __m256i second = load8(w + i);
  return _mm256_or_si256(_mm256_sub_epi32(_mm256_set1_epi32(kWeightOne), second),
                         _mm256_slli_epi32(second, 16));
}

// The (s,t) blend of one camera for each lane, exactly blend.h's sum over four taps (at most
// 255 x 2^20): each row's pair of samples weighed along s with one multiply-add, then
// (kWeightOne - wt) times row t0's sum plus wt times row t1's, the same integer.
LF_AVX2 __m256i st_sum(const RowBytes& row0, const RowBytes& row1, __m256i index,
                       const HalfCameras& cameras, __m256i s_pair, __m256i t_first,
                       __m256i t_second) {
  const __m256i row0_along_s = _mm256_madd_epi16(pick(row0, index, cameras), s_pair);
  const __m256i row1_along_s = _mm256_madd_epi16(pick(row1, index, cameras), s_pair);
  return _mm256_add_epi32(_mm256_mullo_epi32(row0_along_s, t_first),
                          _mm256_mullo_epi32(row1_along_s, t_second));
}

// ---- Shared arithmetic and stores ----

// (sum + 2^19) >> 20: a two-axis sum rounded to 8 bits, as blend.h's round2.
LF_AVX2 __m256i round2x8(__m256i sum) {
  return _mm256_srli_epi32(_mm256_add_epi32(sum, _mm256_set1_epi32(static_cast<int>(kHalf2))),
                           2 * kWeightBits);
}

// sum over four taps of w * sample, rounded, for one channel; x[tap].
LF_AVX2 __m256i blend_channel(const __m256i w[4], const __m256i x[4]) {
  __m256i sum = _mm256_mullo_epi32(w[0], x[0]);
  for (int k = 1; k < 4; ++k) sum = _mm256_add_epi32(sum, _mm256_mullo_epi32(w[k], x[k]));
  return round2x8(sum);
}

// Three channels' values (0..255 per dword) packed as RGBx dwords.
LF_AVX2 __m256i rgbx(const __m256i value[3]) {
  return _mm256_or_si256(
      value[0], _mm256_or_si256(_mm256_slli_epi32(value[1], 8), _mm256_slli_epi32(value[2], 16)));
}

// The three channels of four taps blended and packed as RGBx dwords; x[channel][tap].
LF_AVX2 __m256i blend_rgb(const __m256i w[4], const __m256i x[3][4]) {
  const __m256i value[3] = {blend_channel(w, x[0]), blend_channel(w, x[1]), blend_channel(w, x[2])};
  return rgbx(value);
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

// Writes eight RGB pixels (24 bytes): the first twelve bytes of each 128-bit lane.
LF_AVX2 void store_24(__m256i lanes, std::uint8_t* out) {
  const __m256i packed =
      _mm256_permutevar8x32_epi32(lanes, _mm256_setr_epi32(0, 1, 2, 4, 5, 6, 7, 7));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm256_castsi256_si128(packed));
  _mm_storel_epi64(reinterpret_cast<__m128i*>(out + 16), _mm256_extracti128_si256(packed, 1));
}

// Writes eight RGB pixels from the low three bytes of each lane.
LF_AVX2 void store_rgb8(__m256i rgbx, std::uint8_t* out) {
  const __m256i pack = _mm256_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1,  //
                                        0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1);
  store_24(_mm256_shuffle_epi8(rgbx, pack), out);
}

// ---- The gathers: any columns and rows, one camera (or cell) for the group or two ----

// Channel c of each lane's RGBx dword, zero-extended: a byte shuffle picks byte c of each dword.
LF_AVX2 __m256i channel(__m256i rgbx, int c) {
  return _mm256_shuffle_epi8(rgbx, sample_index(_mm256_setr_epi32(0, 4, 8, 12, 0, 4, 8, 12), c));
}

// Byte offsets of raster pixels (s, t) of an image: t * row_bytes + 3 s.
LF_AVX2 __m256i offsets(const Sources& src, const int* s, const int* t, int i) {
  const __m256i x = load8(s + i);
  const __m256i row_bytes = _mm256_set1_epi32(static_cast<int>(src.row_bytes));
  const __m256i row = _mm256_mullo_epi32(load8(t + i), row_bytes);
  return _mm256_add_epi32(row, _mm256_add_epi32(x, _mm256_add_epi32(x, x)));
}

// True if every lane's four-byte load at `offset` stays within the image.
LF_AVX2 bool loadable(__m256i offset, std::size_t image_bytes) {
  const __m256i limit = _mm256_set1_epi32(static_cast<int>(image_bytes - 4));
  return !any_lane(_mm256_cmpgt_epi32(offset, limit));
}

// The group's camera (or cell) for the gathers: its first lane's or, past a boundary, its last
// lane's (a row crosses a camera boundary at most once in eight pixels, except in extreme views).
struct GroupCameras {
  bool usable = false;
  bool one = false;  // every lane reads the first lane's
  __m256i from_first{};
};

LF_AVX2 GroupCameras group_cameras(__m256i key) {
  GroupCameras g;
  g.from_first = _mm256_cmpeq_epi32(key, broadcast(key, 0));
  g.one = all_lanes(g.from_first);
  g.usable =
      g.one || all_lanes(_mm256_or_si256(g.from_first, _mm256_cmpeq_epi32(key, broadcast(key, 7))));
  return g;
}

// One tap's samples at `offset` for eight lanes, as RGBx dwords (four bytes from each offset):
// from image `a` where the group's first camera is read, from `b` elsewhere; masked lanes read
// nothing, so `b` is not read when every lane reads `a`.
LF_AVX2 __m256i gather2(const std::uint8_t* a, const std::uint8_t* b, const GroupCameras& g,
                        __m256i offset) {
  if (g.one) return _mm256_i32gather_epi32(reinterpret_cast<const int*>(a), offset, 1);
  const __m256i part = _mm256_mask_i32gather_epi32(
      _mm256_setzero_si256(), reinterpret_cast<const int*>(a), offset, g.from_first, 1);
  return _mm256_mask_i32gather_epi32(part, reinterpret_cast<const int*>(b), offset,
                                     _mm256_xor_si256(g.from_first, _mm256_set1_epi32(-1)), 1);
}

// ---- The blends ----

// Nearest: each half's samples straight from its window by one byte shuffle to the output bytes.
LF_AVX2 bool nearest8(const Sources& src, const ChunkTaps& t, int i, std::uint8_t* out) {
  const __m256i key = camera_key(t, src.cameras_u, i);
  const HalfCameras cameras = half_cameras(key);
  const Windows w = cameras.usable ? windows<false>(src, t, i) : Windows{};
  if (w.usable) {
    // Output byte 3p + c of a half takes window byte offset_p + c: spread each lane's offset over
    // its three bytes.
    const __m256i spread = _mm256_setr_epi8(0, 0, 0, 4, 4, 4, 8, 8, 8, 12, 12, 12, -1, -1, -1, -1,
                                            0, 0, 0, 4, 4, 4, 8, 8, 8, 12, 12, 12, -1, -1, -1, -1);
    const __m256i channel_of = _mm256_setr_epi8(0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 0, 0, 0,  //
                                                0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 0, 0, 0);
    const __m256i index = _mm256_add_epi8(_mm256_shuffle_epi8(w.offset0, spread), channel_of);
    const RowBytes row = row_bytes(src, t, i, 0, w.start0, cameras);
    __m256i bytes = _mm256_shuffle_epi8(row.a, index);
    if (cameras.two) {
      bytes = _mm256_blendv_epi8(bytes, _mm256_shuffle_epi8(row.b, index),
                                 _mm256_shuffle_epi8(cameras.from_b, spread));
    }
    store_24(bytes, out);
    return true;
  }
  const GroupCameras g = group_cameras(key);
  if (!g.usable) return false;
  const __m256i offset = offsets(src, t.s0, t.t0, i);
  if (!loadable(offset, src.image_bytes)) return false;
  store_rgb8(gather2(corner_image(src, t, i, 0), corner_image(src, t, i + 7, 0), g, offset), out);
  return true;
}

// uv-bilinear: the same raster pixel in the four cameras of each lane's cell.
LF_AVX2 bool uv_bilinear8(const Sources& src, const ChunkTaps& t, int i, std::uint8_t* out) {
  const __m256i key = cell_key(t, src.cameras_u, i);
  const HalfCameras cameras = half_cameras(key);
  const Windows w = cameras.usable ? windows<false>(src, t, i) : Windows{};
  __m256i x[3][4];
  if (w.usable) {
    const __m256i index[3] = {sample_index(w.offset0, 0), sample_index(w.offset0, 1),
                              sample_index(w.offset0, 2)};
    for (int k = 0; k < 4; ++k) {
      const RowBytes row = row_bytes(src, t, i, k, w.start0, cameras);
      for (int c = 0; c < 3; ++c) x[c][k] = pick(row, index[c], cameras);
    }
  } else {
    const GroupCameras g = group_cameras(key);
    if (!g.usable) return false;
    const __m256i offset = offsets(src, t.s0, t.t0, i);
    if (!loadable(offset, src.image_bytes)) return false;
    for (int k = 0; k < 4; ++k) {
      const __m256i samples =
          gather2(corner_image(src, t, i, k), corner_image(src, t, i + 7, k), g, offset);
      for (int c = 0; c < 3; ++c) x[c][k] = channel(samples, c);
    }
  }
  __m256i weights[4];
  weights4x8(t.wu, t.wv, i, weights);
  store_rgb8(blend_rgb(weights, x), out);
  return true;
}

// uv-bilinear on a refocused plan: each camera column's and row's own raster pixel (kernel.h's
// sb0 for column u1, tb0 for row v1), gathered.
LF_AVX2 bool uv_bilinear8_refocused(const Sources& src, const ChunkTaps& t, int i,
                                    std::uint8_t* out) {
  const GroupCameras g = group_cameras(cell_key(t, src.cameras_u, i));
  if (!g.usable) return false;
  const __m256i offset[4] = {offsets(src, t.s0, t.t0, i), offsets(src, t.sb0, t.t0, i),
                             offsets(src, t.s0, t.tb0, i), offsets(src, t.sb0, t.tb0, i)};
  for (int k = 0; k < 4; ++k) {
    if (!loadable(offset[k], src.image_bytes)) return false;
  }
  __m256i x[3][4];
  for (int k = 0; k < 4; ++k) {
    const __m256i samples =
        gather2(corner_image(src, t, i, k), corner_image(src, t, i + 7, k), g, offset[k]);
    for (int c = 0; c < 3; ++c) x[c][k] = channel(samples, c);
  }
  __m256i weights[4];
  weights4x8(t.wu, t.wv, i, weights);
  store_rgb8(blend_rgb(weights, x), out);
  return true;
}

// st-bilinear: four samples of one camera, columns s0, s1 of rows t0, t1.
LF_AVX2 bool st_bilinear8(const Sources& src, const ChunkTaps& t, int i, std::uint8_t* out) {
  const __m256i key = camera_key(t, src.cameras_u, i);
  const HalfCameras cameras = half_cameras(key);
  const Windows w = cameras.usable ? windows<true>(src, t, i) : Windows{};
  if (w.usable) {
    const RowBytes row0 = row_bytes(src, t, i, 0, w.start0, cameras);
    const RowBytes row1 = row_bytes(src, t, i, 0, w.start1, cameras);
    const __m256i s_pair = weight_pair(t.ws, i);
    const __m256i t_second = load8(t.wt + i),
                  t_first = _mm256_sub_epi32(_mm256_set1_epi32(kWeightOne), t_second);
    __m256i value[3];
    for (int c = 0; c < 3; ++c) {
      value[c] = round2x8(st_sum(row0, row1, pair_index(w.offset0, w.offset1, c), cameras, s_pair,
                                 t_first, t_second));
    }
    store_rgb8(rgbx(value), out);
    return true;
  }
  const GroupCameras g = group_cameras(key);
  if (!g.usable) return false;
  // The (s1, t1) sample lies furthest into the image.
  const __m256i offset[4] = {offsets(src, t.s0, t.t0, i), offsets(src, t.s1, t.t0, i),
                             offsets(src, t.s0, t.t1, i), offsets(src, t.s1, t.t1, i)};
  if (!loadable(offset[3], src.image_bytes)) return false;
  const std::uint8_t* a = corner_image(src, t, i, 0);
  const std::uint8_t* b = corner_image(src, t, i + 7, 0);
  __m256i x[3][4];
  for (int k = 0; k < 4; ++k) {
    const __m256i samples = gather2(a, b, g, offset[k]);
    for (int c = 0; c < 3; ++c) x[c][k] = channel(samples, c);
  }
  __m256i weights[4];
  weights4x8(t.ws, t.wt, i, weights);
  store_rgb8(blend_rgb(weights, x), out);
  return true;
}

// Quadrilinear's (u,v) blend of the four cameras' exact (s,t) sums in 64 bits (at most
// 255 x 2^40), as blend.h does: even and odd dword lanes as 64-bit products, summed, rounded, and
// put back together.
struct UvSums {
  __m256i w_even[4], w_odd[4];
  __m256i even[3], odd[3];

  LF_AVX2 UvSums(const ChunkTaps& t, int i) {
    weights4x8(t.wu, t.wv, i, w_even);
    for (int corner = 0; corner < 4; ++corner)
      w_odd[corner] = _mm256_srli_epi64(w_even[corner], 32);
    const __m256i half =
        _mm256_set1_epi64x(static_cast<long long>(std::uint64_t{1} << (4 * kWeightBits - 1)));
    for (int c = 0; c < 3; ++c) even[c] = odd[c] = half;
  }
  LF_AVX2 void add(int corner, int c, __m256i st) {
    even[c] = _mm256_add_epi64(even[c], _mm256_mul_epu32(w_even[corner], st));
    odd[c] = _mm256_add_epi64(odd[c], _mm256_mul_epu32(w_odd[corner], _mm256_srli_epi64(st, 32)));
  }
  LF_AVX2 void store(std::uint8_t* out) const {
    __m256i value[3];
    for (int c = 0; c < 3; ++c) {
      value[c] = _mm256_or_si256(_mm256_srli_epi64(even[c], 4 * kWeightBits),
                                 _mm256_slli_epi64(_mm256_srli_epi64(odd[c], 4 * kWeightBits), 32));
    }
    store_rgb8(rgbx(value), out);
  }
};

// Quadrilinear: the (s,t) blend of each of the cell's four cameras exactly in 32 bits, then the
// (u,v) blend of those in 64 (UvSums).
LF_AVX2 bool quadrilinear8(const Sources& src, const ChunkTaps& t, int i, std::uint8_t* out) {
  const HalfCameras cameras = half_cameras(cell_key(t, src.cameras_u, i));
  if (!cameras.usable) return false;
  const Windows w = windows<true>(src, t, i);
  if (!w.usable) return false;
  const __m256i s_pair = weight_pair(t.ws, i);
  const __m256i t_second = load8(t.wt + i),
                t_first = _mm256_sub_epi32(_mm256_set1_epi32(kWeightOne), t_second);
  const __m256i index[3] = {pair_index(w.offset0, w.offset1, 0),
                            pair_index(w.offset0, w.offset1, 1),
                            pair_index(w.offset0, w.offset1, 2)};
  UvSums sums(t, i);
  for (int corner = 0; corner < 4; ++corner) {
    const RowBytes row0 = row_bytes(src, t, i, corner, w.start0, cameras);
    const RowBytes row1 = row_bytes(src, t, i, corner, w.start1, cameras);
    for (int c = 0; c < 3; ++c)
      sums.add(corner, c, st_sum(row0, row1, index[c], cameras, s_pair, t_first, t_second));
  }
  sums.store(out);
  return true;
}

// Refocused: the plan was (kernel.h). Nearest and st-bilinear read one camera per pixel, whose
// taps are the first ones either way; uv-bilinear and quadrilinear gather each camera's own
// pixels.
// Quadrilinear on a refocused plan: each camera's own (s,t) cell, gathered (16 samples a pixel),
// its exact (s,t) sum in 32 bits, then the (u,v) blend in 64 (UvSums).
LF_AVX2 bool quadrilinear8_refocused(const Sources& src, const ChunkTaps& t, int i,
                                     std::uint8_t* out) {
  const GroupCameras g = group_cameras(cell_key(t, src.cameras_u, i));
  if (!g.usable) return false;
  // Camera column a's s taps and row b's t taps (kernel.h's ChunkTaps).
  const int* const s0[2] = {t.s0, t.sb0};
  const int* const s1[2] = {t.s1, t.sb1};
  const int* const ws[2] = {t.ws, t.wsb};
  const int* const t0[2] = {t.t0, t.tb0};
  const int* const t1[2] = {t.t1, t.tb1};
  const int* const wt[2] = {t.wt, t.wtb};
  __m256i offset[4][4];
  for (int corner = 0; corner < 4; ++corner) {
    const int a = corner & 1, b = corner >> 1;
    __m256i* o = offset[corner];
    o[0] = offsets(src, s0[a], t0[b], i);
    o[1] = offsets(src, s1[a], t0[b], i);
    o[2] = offsets(src, s0[a], t1[b], i);
    o[3] = offsets(src, s1[a], t1[b], i);
    if (!loadable(o[3], src.image_bytes)) return false;  // (s1, t1) lies furthest in
  }
  UvSums sums(t, i);
  for (int corner = 0; corner < 4; ++corner) {
    const int a = corner & 1, b = corner >> 1;
    __m256i w_st[4];
    weights4x8(ws[a], wt[b], i, w_st);
    const std::uint8_t* first = corner_image(src, t, i, corner);
    const std::uint8_t* last = corner_image(src, t, i + 7, corner);
    __m256i samples[4];
    for (int q = 0; q < 4; ++q) samples[q] = gather2(first, last, g, offset[corner][q]);
    for (int c = 0; c < 3; ++c) {
      __m256i st = _mm256_mullo_epi32(w_st[0], channel(samples[0], c));
      for (int q = 1; q < 4; ++q)
        st = _mm256_add_epi32(st, _mm256_mullo_epi32(w_st[q], channel(samples[q], c)));
      sums.add(corner, c, st);
    }
  }
  sums.store(out);
  return true;
}

template <Scheme S, bool Refocused = false>
LF_AVX2 bool blend8(const Sources& src, const ChunkTaps& t, int i, std::uint8_t* out) {
  if (!all_inside(t, i)) return false;
  if constexpr (S == Scheme::kNearest) {
    return nearest8(src, t, i, out);
  } else if constexpr (S == Scheme::kUVBilinear && Refocused) {
    return uv_bilinear8_refocused(src, t, i, out);
  } else if constexpr (S == Scheme::kUVBilinear) {
    return uv_bilinear8(src, t, i, out);
  } else if constexpr (S == Scheme::kSTBilinear) {
    return st_bilinear8(src, t, i, out);
  } else if constexpr (Refocused) {
    return quadrilinear8_refocused(src, t, i, out);
  } else {
    return quadrilinear8(src, t, i, out);
  }
}

// Pixels [begin, end) of a chunk whose taps are computed: blend8 for each group of eight, the
// portable code for the groups it does not handle and the rest. Returns how many pixels blend8
// blended.
template <Scheme S, bool Refocused = false>
inline int blend_span8(const Sources& src, const ChunkTaps& t, int begin, int end, Rgb8 background,
                       std::uint8_t* row) {
  int vector_pixels = 0;
  int i = begin;
  for (; i + 8 <= end; i += 8) {
    if (blend8<S, Refocused>(src, t, i, row + 3 * i)) {
      vector_pixels += 8;
    } else {
      blend_span<S, Refocused>(src, t, i, i + 8, background, row);
    }
  }
  blend_span<S, Refocused>(src, t, i, end, background, row);
  return vector_pixels;
}

#undef LF_AVX2

}  // namespace lf::detail::inline LF_RENDER_ISA::avx2
