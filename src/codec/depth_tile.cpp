#include "codec/depth_tile.h"

#include <zlib.h>

#include <bit>
#include <string>

#include "common/error.h"

namespace lf {

namespace {

// zlib's default, 6: on the default synthetic dataset's depth maps, level 9 saves 0.04% of the
// bytes in 1.8 times the time, level 1 costs 5% more bytes.
constexpr int kDeflateLevel = Z_DEFAULT_COMPRESSION;

}  // namespace

std::vector<std::uint8_t> encode_depth_tile(const float* values, int width, int height,
                                            std::size_t pitch) {
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  std::vector<std::uint8_t> shuffled(4 * n);
  std::size_t i = 0;
  for (int y = 0; y < height; ++y) {
    const float* row = values + static_cast<std::size_t>(y) * pitch;
    for (int x = 0; x < width; ++x, ++i) {
      const auto bits = std::bit_cast<std::uint32_t>(row[x]);
      shuffled[i] = static_cast<std::uint8_t>(bits);
      shuffled[n + i] = static_cast<std::uint8_t>(bits >> 8);
      shuffled[2 * n + i] = static_cast<std::uint8_t>(bits >> 16);
      shuffled[3 * n + i] = static_cast<std::uint8_t>(bits >> 24);
    }
  }
  uLongf size = compressBound(static_cast<uLong>(shuffled.size()));
  std::vector<std::uint8_t> out(size);
  const int status = compress2(out.data(), &size, shuffled.data(),
                               static_cast<uLong>(shuffled.size()), kDeflateLevel);
  if (status != Z_OK)
    throw Error("cannot deflate a depth tile (zlib error " + std::to_string(status) + ")");
  out.resize(size);
  return out;
}

void decode_depth_tile(std::span<const std::uint8_t> bytes, int width, int height, float* out,
                       std::size_t pitch) {
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  const std::size_t expected = 4 * n;
  // One buffer per thread: decoding a light field's depth allocates once per decoding thread.
  // One byte of room beyond the tile, so that a stream holding more says so (Z_BUF_ERROR) apart
  // from a truncated one (Z_DATA_ERROR).
  thread_local std::vector<std::uint8_t> shuffled;
  shuffled.resize(expected + 1);
  uLongf inflated = static_cast<uLongf>(expected + 1);
  uLong consumed = static_cast<uLong>(bytes.size());
  const int status = uncompress2(shuffled.data(), &inflated, bytes.data(), &consumed);
  const std::string tile = std::to_string(width) + "x" + std::to_string(height) + " depth tile";
  if (status == Z_BUF_ERROR)
    throw Error("inflates to more than the " + std::to_string(expected) + " bytes of a " + tile);
  if (status != Z_OK) {
    throw Error(std::string("does not inflate (zlib: ") +
                (status == Z_DATA_ERROR ? "corrupt or truncated data" : zError(status)) + ")");
  }
  if (inflated != expected) {
    throw Error("inflates to " + std::to_string(inflated) + " bytes, a " + tile + " is " +
                std::to_string(expected));
  }
  if (consumed != bytes.size()) {
    throw Error("has " + std::to_string(bytes.size() - consumed) +
                " bytes after its deflate stream");
  }
  std::size_t i = 0;
  for (int y = 0; y < height; ++y) {
    float* row = out + static_cast<std::size_t>(y) * pitch;
    for (int x = 0; x < width; ++x, ++i) {
      const std::uint32_t bits = std::uint32_t{shuffled[i]} | std::uint32_t{shuffled[n + i]} << 8 |
                                 std::uint32_t{shuffled[2 * n + i]} << 16 |
                                 std::uint32_t{shuffled[3 * n + i]} << 24;
      row[x] = std::bit_cast<float>(bits);
    }
  }
}

void check_depth_tile_header(std::span<const std::uint8_t> bytes) {
  // RFC 1950: compression method 8 (deflate), window at most 32 KiB, no preset dictionary, and
  // the two bytes a multiple of 31.
  const bool ok = bytes.size() >= 2 && (bytes[0] & 0x0F) == 8 && (bytes[0] >> 4) <= 7 &&
                  (bytes[1] & 0x20) == 0 && (bytes[0] * 256 + bytes[1]) % 31 == 0;
  if (!ok) throw Error("is not a zlib stream (no valid zlib header)");
}

}  // namespace lf
