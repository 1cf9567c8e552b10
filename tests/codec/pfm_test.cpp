// PFM files as the HCI benchmark writes them: both byte orders, rows bottom to top, bad headers.
#include "codec/pfm.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

std::vector<std::uint8_t> bytes_of(const std::string& header, const std::vector<float>& samples,
                                   bool big_endian) {
  std::vector<std::uint8_t> bytes(header.begin(), header.end());
  for (const float f : samples) {
    std::uint32_t word;
    std::memcpy(&word, &f, 4);
    for (int b = 0; b < 4; ++b) {
      const int shift = big_endian ? 8 * (3 - b) : 8 * b;
      bytes.push_back(static_cast<std::uint8_t>(word >> shift));
    }
  }
  return bytes;
}

TEST_CASE("PFM: either byte order, the file's first row the image's bottom one") {
  // A 3 x 2 one-channel map: the file holds the bottom row (4, 5, 6) first.
  const std::vector<float> file_order = {4, 5, 6, 1, 2, -1.5f};
  for (const bool big : {false, true}) {
    CAPTURE(big);
    const FloatImage image =
        decode_pfm(bytes_of(big ? "Pf\n3 2\n1.0\n" : "Pf\n3 2\n-1.0\n", file_order, big), "d.pfm");
    CHECK(image.width == 3);
    CHECK(image.height == 2);
    CHECK(image.channels == 1);
    CHECK(image.at(0, 0) == 1);
    CHECK(image.at(2, 0) == -1.5f);
    CHECK(image.at(0, 1) == 4);
    CHECK(image.at(2, 1) == 6);
    const SampleRange r = sample_range(image);
    CHECK(r.min == -1.5f);
    CHECK(r.max == 6);
    CHECK(r.non_finite == 0);
    // Written back in the same byte order, the same bytes.
    CHECK(encode_pfm(image, !big) ==
          bytes_of(big ? "Pf\n3 2\n1\n" : "Pf\n3 2\n-1\n", file_order, big));
  }
  // Three channels, interleaved; header tokens separated by any whitespace.
  const FloatImage rgb =
      decode_pfm(bytes_of("PF 1  2\r\n-0.5\n", {1, 2, 3, 4, 5, 6}, false), "c.pfm");
  CHECK(rgb.channels == 3);
  CHECK(rgb.at(0, 0, 0) == 4);
  CHECK(rgb.at(0, 1, 2) == 3);
  // Infinite depth (background) is counted, not ranged.
  const float inf = std::numeric_limits<float>::infinity();
  const SampleRange r =
      sample_range(decode_pfm(bytes_of("Pf\n2 2\n-1\n", {inf, 2, 3, NAN}, false), "x.pfm"));
  CHECK(r.min == 2);
  CHECK(r.max == 3);
  CHECK(r.non_finite == 2);
}

TEST_CASE("PFM: bad headers and sizes are errors naming the file") {
  const auto error = [](const std::vector<std::uint8_t>& bytes) {
    try {
      decode_pfm(bytes, "gt.pfm");
      return std::string();
    } catch (const Error& e) {
      return std::string(e.what());
    }
  };
  CHECK(error(bytes_of("P6\n2 2\n255\n", {1}, false)) ==
        "gt.pfm: not a PFM file: it starts with 'P6', not PF or Pf");
  CHECK(error(bytes_of("Pf\n2 x\n-1\n", {1, 2, 3, 4}, false)).find("bad header") !=
        std::string::npos);
  CHECK(error(bytes_of("Pf\n0 2\n-1\n", {}, false)).find("out of range") != std::string::npos);
  CHECK(error(bytes_of("Pf\n2 2\n0\n", {1, 2, 3, 4}, false)).find("scale 0") != std::string::npos);
  CHECK(error(bytes_of("Pf\n2 2\n-1\n", {1, 2, 3}, false)) ==
        "gt.pfm: not a PFM file: 12 bytes of samples where 2x2x1 float32 take 16");
  CHECK(error(bytes_of("Pf\n2 2\n-1", {}, false)).find("no data after the header") !=
        std::string::npos);
  CHECK(error({}).find("not PF or Pf") != std::string::npos);
}

}  // namespace
}  // namespace lf
