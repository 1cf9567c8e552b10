#include "codec/pfm.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "common/error.h"
#include "common/file_io.h"
#include "common/parse.h"

namespace lf {

namespace {

bool is_space(std::uint8_t c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

// The header's next whitespace-separated token, at most a few dozen characters.
std::string next_token(std::span<const std::uint8_t> bytes, std::size_t& i) {
  while (i < bytes.size() && is_space(bytes[i])) ++i;
  std::string token;
  while (i < bytes.size() && !is_space(bytes[i]) && token.size() < 64)
    token += static_cast<char>(bytes[i++]);
  return token;
}

std::uint32_t byteswap(std::uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

// Samples are stored in the file's byte order; swapping is needed where the host's differs.
bool host_is_little_endian() {
  return std::endian::native == std::endian::little;
}

}  // namespace

FloatImage decode_pfm(std::span<const std::uint8_t> bytes, const std::filesystem::path& path) {
  const auto fail = [&](const std::string& what) {
    return Error(path.string() + ": not a PFM file: " + what);
  };
  std::size_t i = 0;
  const std::string magic = next_token(bytes, i);
  FloatImage image;
  if (magic == "PF") {
    image.channels = 3;
  } else if (magic == "Pf") {
    image.channels = 1;
  } else {
    throw fail("it starts with '" + magic.substr(0, 8) + "', not PF or Pf");
  }
  const std::string width = next_token(bytes, i), height = next_token(bytes, i),
                    scale_text = next_token(bytes, i);
  double scale = 0;
  try {
    image.width = static_cast<int>(parse_int(width, 1, 65536));
    image.height = static_cast<int>(parse_int(height, 1, 65536));
    scale = parse_double(scale_text);
  } catch (const Error& e) {
    throw fail(std::string("bad header: ") + e.what());
  }
  if (scale == 0) throw fail("scale 0 (its sign gives the byte order)");
  // Exactly one whitespace character ends the header.
  if (i >= bytes.size() || !is_space(bytes[i])) throw fail("no data after the header");
  ++i;
  const std::size_t count = static_cast<std::size_t>(image.width) * image.height *
                            static_cast<std::size_t>(image.channels);
  if (bytes.size() - i != count * 4) {
    throw fail(std::to_string(bytes.size() - i) + " bytes of samples where " +
               std::to_string(image.width) + "x" + std::to_string(image.height) + "x" +
               std::to_string(image.channels) + " float32 take " + std::to_string(count * 4));
  }
  const bool swap = (scale < 0) != host_is_little_endian();
  image.values.resize(count);
  const std::size_t row_values = static_cast<std::size_t>(image.width) * image.channels;
  for (int file_row = 0; file_row < image.height; ++file_row) {
    // The file's first row is the image's bottom one.
    float* out = image.values.data() + (image.height - 1 - file_row) * row_values;
    const std::uint8_t* in = bytes.data() + i + file_row * row_values * 4;
    for (std::size_t v = 0; v < row_values; ++v) {
      std::uint32_t word;
      std::memcpy(&word, in + v * 4, 4);
      if (swap) word = byteswap(word);
      std::memcpy(out + v, &word, 4);
    }
  }
  return image;
}

FloatImage read_pfm_file(const std::filesystem::path& path) {
  return decode_pfm(read_file(path), path);
}

std::vector<std::uint8_t> encode_pfm(const FloatImage& image, bool little_endian) {
  const std::string header = std::string(image.channels == 3 ? "PF" : "Pf") + "\n" +
                             std::to_string(image.width) + " " + std::to_string(image.height) +
                             "\n" + (little_endian ? "-1" : "1") + "\n";
  std::vector<std::uint8_t> bytes(header.begin(), header.end());
  const bool swap = little_endian != host_is_little_endian();
  const std::size_t row_values = static_cast<std::size_t>(image.width) * image.channels;
  for (int file_row = 0; file_row < image.height; ++file_row) {
    const float* in = image.values.data() + (image.height - 1 - file_row) * row_values;
    for (std::size_t v = 0; v < row_values; ++v) {
      std::uint32_t word;
      std::memcpy(&word, in + v, 4);
      if (swap) word = byteswap(word);
      const auto* b = reinterpret_cast<const std::uint8_t*>(&word);
      bytes.insert(bytes.end(), b, b + 4);
    }
  }
  return bytes;
}

SampleRange sample_range(const FloatImage& image) {
  SampleRange r;
  r.min = std::numeric_limits<float>::infinity();
  r.max = -std::numeric_limits<float>::infinity();
  for (const float v : image.values) {
    if (!std::isfinite(v)) {
      ++r.non_finite;
      continue;
    }
    r.min = std::min(r.min, v);
    r.max = std::max(r.max, v);
  }
  return r;
}

}  // namespace lf
