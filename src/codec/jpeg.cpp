#include "codec/jpeg.h"

#include <turbojpeg.h>

#include "common/error.h"

namespace lf {

std::string to_string(ChromaSubsampling s) { return s == ChromaSubsampling::k444 ? "444" : "420"; }

ChromaSubsampling parse_chroma_subsampling(const std::string& text) {
  if (text == "444" || text == "4:4:4") return ChromaSubsampling::k444;
  if (text == "420" || text == "4:2:0") return ChromaSubsampling::k420;
  throw Error("'" + text + "' is not a chroma subsampling (444 or 420)");
}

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
    if (compressor_ == nullptr) throw Error(std::string("cannot start JPEG encoder: ") + tjGetErrorStr2(nullptr));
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
                            ChromaSubsampling subsampling, std::vector<std::uint8_t>& out) {
  if (quality < 1 || quality > 100) throw Error("JPEG quality must be in [1, 100]");
  if (compressor_ == nullptr) {
    compressor_ = tjInitCompress();
    if (compressor_ == nullptr) throw Error(std::string("cannot start JPEG encoder: ") + tjGetErrorStr2(nullptr));
  }
  const int samp = subsampling == ChromaSubsampling::k444 ? TJSAMP_444 : TJSAMP_420;
  out.resize(tjBufSize(width, height, samp));
  unsigned char* buffer = out.data();
  unsigned long size = out.size();
  if (tjCompress2(compressor_, rgb, width, 0, height, TJPF_RGB, &buffer, &size, samp, quality,
                  TJFLAG_NOREALLOC | TJFLAG_ACCURATEDCT) != 0) {
    throw Error(std::string("JPEG encoding failed: ") + tjGetErrorStr2(compressor_));
  }
  out.resize(size);
}

JpegHeader JpegCodec::header(std::span<const std::uint8_t> jpeg) {
  if (decompressor_ == nullptr) {
    decompressor_ = tjInitDecompress();
    if (decompressor_ == nullptr) throw Error(std::string("cannot start JPEG decoder: ") + tjGetErrorStr2(nullptr));
  }
  int width = 0, height = 0, samp = 0, colorspace = 0;
  if (tjDecompressHeader3(decompressor_, jpeg.data(), static_cast<unsigned long>(jpeg.size()),
                          &width, &height, &samp, &colorspace) != 0) {
    throw Error(std::string("not a valid JPEG: ") + tjGetErrorStr2(decompressor_));
  }
  return {width, height};
}

void JpegCodec::decode_into(std::span<const std::uint8_t> jpeg, std::uint8_t* rgb, int width,
                            int height, std::size_t pitch) {
  const JpegHeader h = header(jpeg);
  if (h.width != width || h.height != height) {
    throw Error("JPEG is " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                ", expected " + std::to_string(width) + "x" + std::to_string(height));
  }
  if (tjDecompress2(decompressor_, jpeg.data(), static_cast<unsigned long>(jpeg.size()), rgb, width,
                    static_cast<int>(pitch), height, TJPF_RGB, TJFLAG_ACCURATEDCT | TJFLAG_STOPONWARNING) != 0) {
    // Warnings (a truncated scan the decoder padded) are errors too: never show a damaged image.
    throw Error(std::string("corrupt JPEG: ") + tjGetErrorStr2(decompressor_));
  }
}

void JpegCodec::decode(std::span<const std::uint8_t> jpeg, Image& out) {
  const JpegHeader h = header(jpeg);
  if (out.width != h.width || out.height != h.height) out = Image(h.width, h.height);
  decode_into(jpeg, out.pixels.data(), h.width, h.height, out.row_bytes());
}

std::vector<std::uint8_t> encode_jpeg(const Image& image, int quality, ChromaSubsampling subsampling) {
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
