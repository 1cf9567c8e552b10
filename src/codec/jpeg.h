// JPEG encoding and decoding of RGB8 images through the TurboJPEG API. A codec object keeps its
// library handle and output buffer between calls (the server encodes every remote frame into a
// reused buffer); one object per thread.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "common/image.h"
#include "common/yuv_image.h"

namespace lf {

std::string to_string(ChromaSubsampling s);  // ChromaSubsampling: common/yuv_image.h
ChromaSubsampling parse_chroma_subsampling(const std::string& text);  // "444" or "420"

// The encoder's forward DCT: libjpeg's accurate integer DCT (islow) or its fast integer one
// (ifast, TJFLAG_FASTDCT), slightly less exact and, with libjpeg-turbo's SIMD code, hardly
// quicker (docs/results.md).
enum class JpegDct { kAccurate, kFast };

std::string to_string(JpegDct dct);
JpegDct parse_jpeg_dct(const std::string& text);  // "accurate" or "fast"

struct JpegHeader {
  int width = 0;
  int height = 0;
  // 4:4:4 or 4:2:0 chroma; empty for other layouts (4:2:2, 4:4:0, greyscale, ...).
  std::optional<ChromaSubsampling> subsampling;
};

class JpegCodec {
 public:
  JpegCodec();
  ~JpegCodec();
  JpegCodec(const JpegCodec&) = delete;
  JpegCodec& operator=(const JpegCodec&) = delete;

  // Encodes and returns a view of the codec's own buffer, valid until the next encode.
  std::span<const std::uint8_t> encode(const std::uint8_t* rgb, int width, int height, int quality,
                                       ChromaSubsampling subsampling);
  std::span<const std::uint8_t> encode(const Image& image, int quality,
                                       ChromaSubsampling subsampling) {
    return encode(image.pixels.data(), image.width, image.height, quality, subsampling);
  }
  // Encodes into `out` (resized to the JPEG's size; its capacity is reused across calls).
  void encode_into(const std::uint8_t* rgb, int width, int height, int quality,
                   ChromaSubsampling subsampling, std::vector<std::uint8_t>& out,
                   JpegDct dct = JpegDct::kAccurate);
  // Encodes YCbCr planes (no colour conversion: TurboJPEG's YUV interface) into `out`, as
  // encode_into does. A frame's planes as yuv_image.h describes them give the JPEG its RGB8
  // pixels would (but for a 4:2:0 frame's partial edge blocks, yuv_image.h says why).
  void encode_yuv_into(const YuvImage& yuv, int quality, std::vector<std::uint8_t>& out,
                       JpegDct dct = JpegDct::kAccurate);
  // TurboJPEG's own colour conversion (and downsampling) of RGB8 pixels into `out`'s planes:
  // what encode() compresses, and what the renderer's YCbCr output is tested against.
  void rgb_to_yuv(const Image& image, ChromaSubsampling subsampling, YuvImage& out);
  // Reads the header only; throws lf::Error on data that is not a JPEG.
  JpegHeader header(std::span<const std::uint8_t> jpeg);
  // Decodes into `out`, resizing it; throws lf::Error on corrupt data.
  void decode(std::span<const std::uint8_t> jpeg, Image& out);
  // Decodes into a caller-owned RGB8 raster with `pitch` bytes per row (a tile into its image).
  void decode_into(std::span<const std::uint8_t> jpeg, std::uint8_t* rgb, int width, int height,
                   std::size_t pitch);

 private:
  void* compressor_ = nullptr;
  void* decompressor_ = nullptr;
  unsigned char* buffer_ = nullptr;
  unsigned long buffer_size_ = 0;
};

// The IJG quality (1..100) whose scaled standard luminance table is nearest (least absolute
// difference) to the file's first quantisation table: what libjpeg, TurboJPEG and most tools
// wrote. `exact` says whether the tables are identical. Throws lf::Error when the data has no
// quantisation table.
struct JpegQuality {
  int quality = 0;
  bool exact = false;
};
JpegQuality estimate_jpeg_quality(std::span<const std::uint8_t> jpeg);

// Convenience forms with a temporary codec.
std::vector<std::uint8_t> encode_jpeg(const Image& image, int quality,
                                      ChromaSubsampling subsampling = ChromaSubsampling::k420);
Image decode_jpeg(std::span<const std::uint8_t> jpeg);

}  // namespace lf
