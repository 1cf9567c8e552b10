// A frame as YCbCr planes, the form the JPEG encoder consumes: the renderer writes it
// (render.h's render into a YuvImage) and the codec compresses it without converting colour
// (codec/jpeg.h's encode_yuv_into).
//
// The samples are JFIF's full-range YCbCr, computed exactly as libjpeg computes them from RGB8
// (jccolor.c: 16-bit fixed point, Y rounded to nearest, Cb and Cr with libjpeg's bias), and at
// 4:2:0 the chroma of each 2x2 block is libjpeg's downsampling of those (jcsample.c: the sum of
// the four plus a bias alternating 1, 2 along the row, over 4). At 4:2:0 every plane covers the
// frame padded to even width and height by repeating its last column and row, as libjpeg pads
// it (TurboJPEG's tjPlaneWidth and tjPlaneHeight). So a frame's planes are the ones TurboJPEG
// computes from its RGB8 pixels (tjEncodeYUVPlanes), and the JPEG made from them is the RGB
// path's at 4:4:4 and for 4:2:0 frames of whole 16 px blocks. In a partial block of a 4:2:0
// frame TurboJPEG's YUV interface repeats the chroma plane's last sample where its RGB path
// repeats the last pixel before downsampling, so those edge blocks differ slightly (decoded,
// over 50 dB apart; tests/codec).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lf {

enum class ChromaSubsampling { k444, k420 };

struct YuvImage {
  int width = 0;  // the frame's, in pixels
  int height = 0;
  ChromaSubsampling subsampling = ChromaSubsampling::k420;
  // The Y plane, then Cb, then Cr, each plane's rows without padding.
  std::vector<std::uint8_t> data;

  // Sets the frame's size and layout and sizes `data` for it (its capacity is reused).
  void reshape(int w, int h, ChromaSubsampling s) {
    width = w;
    height = h;
    subsampling = s;
    data.resize(luma_bytes() + 2 * chroma_bytes());
  }

  bool half_chroma() const { return subsampling == ChromaSubsampling::k420; }
  // The planes' sizes, padding included.
  int luma_width() const { return half_chroma() ? width + (width & 1) : width; }
  int luma_height() const { return half_chroma() ? height + (height & 1) : height; }
  int chroma_width() const { return half_chroma() ? luma_width() / 2 : width; }
  int chroma_height() const { return half_chroma() ? luma_height() / 2 : height; }
  std::size_t luma_bytes() const {
    return static_cast<std::size_t>(luma_width()) * static_cast<std::size_t>(luma_height());
  }
  std::size_t chroma_bytes() const {
    return static_cast<std::size_t>(chroma_width()) * static_cast<std::size_t>(chroma_height());
  }

  // Plane 0 (Y), 1 (Cb) or 2 (Cr), and its row bytes.
  std::uint8_t* plane(int component) {
    return data.data() + (component == 0 ? 0 : luma_bytes() + (component - 1) * chroma_bytes());
  }
  const std::uint8_t* plane(int component) const {
    return data.data() + (component == 0 ? 0 : luma_bytes() + (component - 1) * chroma_bytes());
  }
  int plane_width(int component) const { return component == 0 ? luma_width() : chroma_width(); }
  int plane_height(int component) const { return component == 0 ? luma_height() : chroma_height(); }
};

}  // namespace lf
