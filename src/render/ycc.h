// Internal to src/render: RGB8 rows to the JPEG encoder's YCbCr planes (common/yuv_image.h says
// which values: libjpeg's own conversion and 4:2:0 downsampling, exactly), the portable form of
// each conversion (the vector ones, ycc_avx2.h, compute the same bytes), and the band loop that
// render() into a YuvImage runs: each row pair blended into a small RGB band and converted while
// it is still in the first-level cache.
#pragma once

#include <cstdint>
#include <vector>

#include "common/yuv_image.h"
#include "render/isa_namespace.h"

namespace lf::detail {

// Rows of `pixels` RGB8 pixels (an even count): two into two luma rows and one row each of Cb
// and Cr with pixels / 2 samples (4:2:0); or one into a row of each plane (4:4:4). The vector
// forms read up to 32 bytes past each RGB row.
using Ycc420Function = void (*)(const std::uint8_t* rgb0, const std::uint8_t* rgb1, int pixels,
                                std::uint8_t* y0, std::uint8_t* y1, std::uint8_t* cb,
                                std::uint8_t* cr);
using Ycc444Function = void (*)(const std::uint8_t* rgb, int pixels, std::uint8_t* y,
                                std::uint8_t* cb, std::uint8_t* cr);

struct YccLoops {
  Ycc420Function rows420 = nullptr;
  Ycc444Function row444 = nullptr;
};

// Bytes an RGB band row may be read past its last pixel by the conversions.
constexpr int kYccOverread = 32;

}  // namespace lf::detail

namespace lf::detail::inline LF_RENDER_ISA {

// libjpeg's jccolor.c: 16 fractional bits, FIX(x) = x * 2^16 rounded.
constexpr std::int32_t kYR = 19595, kYG = 38470, kYB = 7471;       // 0.29900, 0.58700, 0.11400
constexpr std::int32_t kCbR = -11059, kCbG = -21709;               // -0.16874, -0.33126; B: 0.5
constexpr std::int32_t kCrG = -27439, kCrB = -5329;                // -0.41869, -0.08131; R: 0.5
constexpr std::int32_t kHalfY = 1 << 15;                           // Y rounds to nearest
constexpr std::int32_t kChromaBias = (128 << 16) + (1 << 15) - 1;  // CBCR_OFFSET + ONE_HALF - 1

inline std::int32_t luma(std::int32_t r, std::int32_t g, std::int32_t b) {
  return (kYR * r + kYG * g + kYB * b + kHalfY) >> 16;
}
inline std::int32_t chroma_b(std::int32_t r, std::int32_t g, std::int32_t b) {
  return (kCbR * r + kCbG * g + (b << 15) + kChromaBias) >> 16;
}
inline std::int32_t chroma_r(std::int32_t r, std::int32_t g, std::int32_t b) {
  return ((r << 15) + kCrG * g + kCrB * b + kChromaBias) >> 16;
}

// The 4:2:0 rows from sample pair `first` on (the vector forms' tail).
inline void ycc420_rows_from(const std::uint8_t* rgb0, const std::uint8_t* rgb1, int pixels,
                             int first, std::uint8_t* y0, std::uint8_t* y1, std::uint8_t* cb,
                             std::uint8_t* cr) {
  for (int j = first; j < pixels / 2; ++j) {
    std::int32_t sum_b = 0, sum_r = 0;
    const std::uint8_t* rows[2] = {rgb0, rgb1};
    std::uint8_t* lumas[2] = {y0, y1};
    for (int k = 0; k < 2; ++k) {
      for (int x = 2 * j; x < 2 * j + 2; ++x) {
        const std::uint8_t* p = rows[k] + 3 * x;
        lumas[k][x] = static_cast<std::uint8_t>(luma(p[0], p[1], p[2]));
        sum_b += chroma_b(p[0], p[1], p[2]);
        sum_r += chroma_r(p[0], p[1], p[2]);
      }
    }
    // jcsample.c's h2v2_downsample: the bias alternates 1, 2 along the output row.
    const std::int32_t bias = 1 + (j & 1);
    cb[j] = static_cast<std::uint8_t>((sum_b + bias) >> 2);
    cr[j] = static_cast<std::uint8_t>((sum_r + bias) >> 2);
  }
}

inline void ycc444_row_from(const std::uint8_t* rgb, int pixels, int first, std::uint8_t* y,
                            std::uint8_t* cb, std::uint8_t* cr) {
  for (int x = first; x < pixels; ++x) {
    const std::uint8_t* p = rgb + 3 * x;
    y[x] = static_cast<std::uint8_t>(luma(p[0], p[1], p[2]));
    cb[x] = static_cast<std::uint8_t>(chroma_b(p[0], p[1], p[2]));
    cr[x] = static_cast<std::uint8_t>(chroma_r(p[0], p[1], p[2]));
  }
}

inline void ycc420_rows(const std::uint8_t* rgb0, const std::uint8_t* rgb1, int pixels,
                        std::uint8_t* y0, std::uint8_t* y1, std::uint8_t* cb, std::uint8_t* cr) {
  ycc420_rows_from(rgb0, rgb1, pixels, 0, y0, y1, cb, cr);
}
inline void ycc444_row(const std::uint8_t* rgb, int pixels, std::uint8_t* y, std::uint8_t* cb,
                       std::uint8_t* cr) {
  ycc444_row_from(rgb, pixels, 0, y, cb, cr);
}

// Rows [y_begin, y_end) of `out` (y_begin even; y_end even or the frame's height), each RGB row
// made by render_row(y, rgb) into a band of the calling thread's and converted by `ycc`. The
// padding column and row of a 4:2:0 frame repeat its last pixel and row (yuv_image.h).
template <class RenderRow>
void render_ycc_rows(const YccLoops& ycc, int y_begin, int y_end, RenderRow&& render_row,
                     YuvImage& out) {
  const int width = out.width, height = out.height;
  const int pixels = out.luma_width();  // even at 4:2:0
  const std::size_t stride = 3 * static_cast<std::size_t>(pixels) + kYccOverread;
  thread_local std::vector<std::uint8_t> band;
  if (band.size() < 2 * stride) band.resize(2 * stride);
  std::uint8_t* rgb[2] = {band.data(), band.data() + stride};
  const auto row_of = [&out](int component, int y) {
    return out.plane(component) + static_cast<std::size_t>(out.plane_width(component)) * y;
  };
  if (!out.half_chroma()) {
    for (int y = y_begin; y < y_end; ++y) {
      render_row(y, rgb[0]);
      ycc.row444(rgb[0], pixels, row_of(0, y), row_of(1, y), row_of(2, y));
    }
    return;
  }
  for (int y = y_begin; y < y_end; y += 2) {
    const int rows = y + 1 < height ? 2 : 1;
    for (int k = 0; k < rows; ++k) {
      render_row(y + k, rgb[k]);
      if (pixels != width) {  // repeat the last pixel into the padding column
        for (int c = 0; c < 3; ++c) rgb[k][3 * width + c] = rgb[k][3 * (width - 1) + c];
      }
    }
    ycc.rows420(rgb[0], rgb[rows - 1], pixels, row_of(0, y), row_of(0, y + 1), row_of(1, y / 2),
                row_of(2, y / 2));
  }
}

}  // namespace lf::detail::inline LF_RENDER_ISA
