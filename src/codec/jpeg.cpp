#include "codec/jpeg.h"

#include <turbojpeg.h>

#include <algorithm>
#include <cstdlib>

#include "common/error.h"

namespace lf {

std::string to_string(ChromaSubsampling s) {
  return s == ChromaSubsampling::k444 ? "444" : "420";
}

ChromaSubsampling parse_chroma_subsampling(const std::string& text) {
  if (text == "444" || text == "4:4:4") return ChromaSubsampling::k444;
  if (text == "420" || text == "4:2:0") return ChromaSubsampling::k420;
  throw Error("'" + text + "' is not a chroma subsampling (444 or 420)");
}

std::string to_string(JpegDct dct) {
  return dct == JpegDct::kFast ? "fast" : "accurate";
}

JpegDct parse_jpeg_dct(const std::string& text) {
  if (text == "accurate") return JpegDct::kAccurate;
  if (text == "fast") return JpegDct::kFast;
  throw Error("'" + text + "' is not a JPEG DCT (accurate or fast)");
}

namespace {

int dct_flag(JpegDct dct) {
  return dct == JpegDct::kFast ? TJFLAG_FASTDCT : TJFLAG_ACCURATEDCT;
}

int tj_subsampling(ChromaSubsampling s) {
  return s == ChromaSubsampling::k444 ? TJSAMP_444 : TJSAMP_420;
}

}  // namespace

JpegCodec::JpegCodec() = default;

JpegCodec::~JpegCodec() {
  if (compressor_ != nullptr) tjDestroy(compressor_);
  if (decompressor_ != nullptr) tjDestroy(decompressor_);
  if (buffer_ != nullptr) tjFree(buffer_);
}

std::span<const std::uint8_t> JpegCodec::encode(const std::uint8_t* rgb, int width, int height,
                                                int quality, ChromaSubsampling subsampling) {
  if (quality < 1 || quality > 100) throw Error("JPEG quality must be in [1, 100]");
  if (compressor_ == nullptr) {
    compressor_ = tjInitCompress();
    if (compressor_ == nullptr)
      throw Error(std::string("cannot start JPEG encoder: ") + tjGetErrorStr2(nullptr));
  }
  const int samp = subsampling == ChromaSubsampling::k444 ? TJSAMP_444 : TJSAMP_420;
  // Grow the reused buffer to the worst case once, so TurboJPEG never reallocates it.
  const unsigned long needed = tjBufSize(width, height, samp);
  if (buffer_size_ < needed) {
    if (buffer_ != nullptr) tjFree(buffer_);
    buffer_ = tjAlloc(static_cast<int>(needed));
    if (buffer_ == nullptr) throw Error("out of memory for JPEG buffer");
    buffer_size_ = needed;
  }
  unsigned long size = buffer_size_;
  if (tjCompress2(compressor_, rgb, width, 0, height, TJPF_RGB, &buffer_, &size, samp, quality,
                  TJFLAG_NOREALLOC | TJFLAG_ACCURATEDCT) != 0) {
    throw Error(std::string("JPEG encoding failed: ") + tjGetErrorStr2(compressor_));
  }
  return {buffer_, size};
}

void JpegCodec::encode_into(const std::uint8_t* rgb, int width, int height, int quality,
                            ChromaSubsampling subsampling, std::vector<std::uint8_t>& out,
                            JpegDct dct) {
  if (quality < 1 || quality > 100) throw Error("JPEG quality must be in [1, 100]");
  if (compressor_ == nullptr) {
    compressor_ = tjInitCompress();
    if (compressor_ == nullptr)
      throw Error(std::string("cannot start JPEG encoder: ") + tjGetErrorStr2(nullptr));
  }
  const int samp = tj_subsampling(subsampling);
  out.resize(tjBufSize(width, height, samp));
  unsigned char* buffer = out.data();
  unsigned long size = out.size();
  if (tjCompress2(compressor_, rgb, width, 0, height, TJPF_RGB, &buffer, &size, samp, quality,
                  TJFLAG_NOREALLOC | dct_flag(dct)) != 0) {
    throw Error(std::string("JPEG encoding failed: ") + tjGetErrorStr2(compressor_));
  }
  out.resize(size);
}

void JpegCodec::encode_yuv_into(const YuvImage& yuv, int quality, std::vector<std::uint8_t>& out,
                                JpegDct dct) {
  if (quality < 1 || quality > 100) throw Error("JPEG quality must be in [1, 100]");
  if (yuv.data.size() < yuv.luma_bytes() + 2 * yuv.chroma_bytes())
    throw Error("YCbCr planes smaller than their frame");
  if (compressor_ == nullptr) {
    compressor_ = tjInitCompress();
    if (compressor_ == nullptr)
      throw Error(std::string("cannot start JPEG encoder: ") + tjGetErrorStr2(nullptr));
  }
  const int samp = tj_subsampling(yuv.subsampling);
  out.resize(tjBufSize(yuv.width, yuv.height, samp));
  unsigned char* buffer = out.data();
  unsigned long size = out.size();
  const unsigned char* planes[3] = {yuv.plane(0), yuv.plane(1), yuv.plane(2)};
  const int strides[3] = {yuv.plane_width(0), yuv.plane_width(1), yuv.plane_width(2)};
  if (tjCompressFromYUVPlanes(compressor_, planes, yuv.width, strides, yuv.height, samp, &buffer,
                              &size, quality, TJFLAG_NOREALLOC | dct_flag(dct)) != 0) {
    throw Error(std::string("JPEG encoding failed: ") + tjGetErrorStr2(compressor_));
  }
  out.resize(size);
}

void JpegCodec::rgb_to_yuv(const Image& image, ChromaSubsampling subsampling, YuvImage& out) {
  if (compressor_ == nullptr) {
    compressor_ = tjInitCompress();
    if (compressor_ == nullptr)
      throw Error(std::string("cannot start JPEG encoder: ") + tjGetErrorStr2(nullptr));
  }
  out.reshape(image.width, image.height, subsampling);
  unsigned char* planes[3] = {out.plane(0), out.plane(1), out.plane(2)};
  int strides[3] = {out.plane_width(0), out.plane_width(1), out.plane_width(2)};
  if (tjEncodeYUVPlanes(compressor_, image.pixels.data(), image.width, 0, image.height, TJPF_RGB,
                        planes, strides, tj_subsampling(subsampling), 0) != 0) {
    throw Error(std::string("colour conversion failed: ") + tjGetErrorStr2(compressor_));
  }
}

JpegHeader JpegCodec::header(std::span<const std::uint8_t> jpeg) {
  if (decompressor_ == nullptr) {
    decompressor_ = tjInitDecompress();
    if (decompressor_ == nullptr)
      throw Error(std::string("cannot start JPEG decoder: ") + tjGetErrorStr2(nullptr));
  }
  int width = 0, height = 0, samp = 0, colorspace = 0;
  if (tjDecompressHeader3(decompressor_, jpeg.data(), static_cast<unsigned long>(jpeg.size()),
                          &width, &height, &samp, &colorspace) != 0) {
    throw Error(std::string("not a valid JPEG: ") + tjGetErrorStr2(decompressor_));
  }
  JpegHeader h{width, height, std::nullopt};
  if (samp == TJSAMP_444) h.subsampling = ChromaSubsampling::k444;
  if (samp == TJSAMP_420) h.subsampling = ChromaSubsampling::k420;
  return h;
}

void JpegCodec::decode_into(std::span<const std::uint8_t> jpeg, std::uint8_t* rgb, int width,
                            int height, std::size_t pitch) {
  const JpegHeader h = header(jpeg);
  if (h.width != width || h.height != height) {
    throw Error("JPEG is " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                ", expected " + std::to_string(width) + "x" + std::to_string(height));
  }
  if (tjDecompress2(decompressor_, jpeg.data(), static_cast<unsigned long>(jpeg.size()), rgb, width,
                    static_cast<int>(pitch), height, TJPF_RGB,
                    TJFLAG_ACCURATEDCT | TJFLAG_STOPONWARNING) != 0) {
    // Warnings (a truncated scan the decoder padded) are errors too: never show a damaged image.
    throw Error(std::string("corrupt JPEG: ") + tjGetErrorStr2(decompressor_));
  }
}

void JpegCodec::decode(std::span<const std::uint8_t> jpeg, Image& out) {
  const JpegHeader h = header(jpeg);
  if (out.width != h.width || out.height != h.height) out = Image(h.width, h.height);
  decode_into(jpeg, out.pixels.data(), h.width, h.height, out.row_bytes());
}

JpegQuality estimate_jpeg_quality(std::span<const std::uint8_t> jpeg) {
  // The JPEG standard's example luminance table (Annex K), in natural order, as libjpeg scales it.
  static constexpr int kLuminance[64] = {
      16, 11, 10, 16, 24,  40,  51,  61,  12, 12, 14, 19, 26,  58,  60,  55,
      14, 13, 16, 24, 40,  57,  69,  56,  14, 17, 22, 29, 51,  87,  80,  62,
      18, 22, 37, 56, 68,  109, 103, 77,  24, 35, 55, 64, 81,  104, 113, 92,
      49, 64, 78, 87, 103, 121, 120, 101, 72, 92, 95, 98, 112, 100, 103, 99};
  // Zig-zag position -> natural position: DQT segments list their 64 entries in zig-zag order.
  static constexpr int kNatural[64] = {
      0,  1,  8,  16, 9,  2,  3,  10, 17, 24, 32, 25, 18, 11, 4,  5,  12, 19, 26, 33, 40, 48,
      41, 34, 27, 20, 13, 6,  7,  14, 21, 28, 35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23,
      30, 37, 44, 51, 58, 59, 52, 45, 38, 31, 39, 46, 53, 60, 61, 54, 47, 55, 62, 63};
  // Find the first DQT segment (marker FF DB) among the header segments.
  int table[64];
  bool found = false;
  std::size_t pos = 2;
  while (!found && pos + 4 <= jpeg.size() && jpeg[pos] == 0xFF) {
    const int marker = jpeg[pos + 1];
    const std::size_t length = (static_cast<std::size_t>(jpeg[pos + 2]) << 8) | jpeg[pos + 3];
    if (marker == 0xDA || length < 2 || pos + 2 + length > jpeg.size())
      break;  // start of scan, or damaged
    if (marker == 0xDB && length >= 3) {
      const std::size_t body = pos + 4;
      const bool sixteen_bit = (jpeg[body] >> 4) != 0;
      if (length >= 3 + 64 * (sixteen_bit ? 2u : 1u)) {
        for (int i = 0; i < 64; ++i) {
          table[kNatural[i]] = sixteen_bit ? (jpeg[body + 1 + 2 * i] << 8) | jpeg[body + 2 + 2 * i]
                                           : jpeg[body + 1 + i];
        }
        found = true;
      }
    }
    pos += 2 + length;
  }
  if (jpeg.size() < 2 || jpeg[0] != 0xFF || jpeg[1] != 0xD8 || !found)
    throw Error("no JPEG quantisation table found");
  JpegQuality best{0, false};
  long best_distance = -1;
  for (int q = 1; q <= 100; ++q) {
    const long scale = q < 50 ? 5000 / q : 200 - 2 * q;
    long distance = 0;
    for (int i = 0; i < 64; ++i) {
      const long entry = std::clamp((kLuminance[i] * scale + 50) / 100, 1L, 255L);
      distance += std::abs(entry - table[i]);
    }
    if (best_distance < 0 || distance < best_distance) {
      best_distance = distance;
      best = {q, distance == 0};
    }
  }
  return best;
}

std::vector<std::uint8_t> encode_jpeg(const Image& image, int quality,
                                      ChromaSubsampling subsampling) {
  JpegCodec codec;
  const auto bytes = codec.encode(image, quality, subsampling);
  return {bytes.begin(), bytes.end()};
}

Image decode_jpeg(std::span<const std::uint8_t> jpeg) {
  JpegCodec codec;
  Image out;
  codec.decode(jpeg, out);
  return out;
}

}  // namespace lf
