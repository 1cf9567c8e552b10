// PFM files (Portable Float Map), the format of the HCI benchmark's ground-truth disparity and
// depth maps: a text header "PF" (three channels) or "Pf" (one), the width and height, and a
// scale whose sign gives the byte order (negative: little endian); then width x height float32
// samples per channel, rows from the bottom of the image to its top.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

namespace lf {

// Float samples in raster order, as the project's images: rows top to bottom, channels
// interleaved.
struct FloatImage {
  int width = 0;
  int height = 0;
  int channels = 1;  // 1 or 3
  std::vector<float> values;

  float at(int x, int y, int channel = 0) const {
    return values[(static_cast<std::size_t>(y) * width + x) * channels + channel];
  }
};

// Throws lf::Error naming `path` when the bytes are not a PFM file: a bad magic, size or scale,
// or fewer or more sample bytes than the header says.
FloatImage decode_pfm(std::span<const std::uint8_t> bytes, const std::filesystem::path& path);
FloatImage read_pfm_file(const std::filesystem::path& path);
// A PFM file of the image in the given byte order (scale -1 or 1).
std::vector<std::uint8_t> encode_pfm(const FloatImage& image, bool little_endian = true);

// The smallest and largest finite sample, and how many samples are not finite (infinite depth
// of background pixels, NaN holes). With no finite sample, min > max.
struct SampleRange {
  float min = 0, max = 0;
  std::size_t non_finite = 0;
};
SampleRange sample_range(const FloatImage& image);

}  // namespace lf
