// Reading and writing image files by content (PNG or JPEG signature) and by extension.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>

#include "common/image.h"

namespace lf {

// Reads a PNG or JPEG file; the error names the file.
Image read_image_file(const std::filesystem::path& path);
// Decodes a PNG or JPEG file's bytes (recognised by their signature); errors name `path`.
Image decode_image_file(std::span<const std::uint8_t> bytes, const std::filesystem::path& path);
bool is_jpeg(std::span<const std::uint8_t> bytes);
bool is_png(std::span<const std::uint8_t> bytes);
// Writes atomically, as PNG for ".png" and JPEG (the given quality, 4:4:4) for ".jpg"/".jpeg".
void write_image_file(const std::filesystem::path& path, const Image& image, int jpeg_quality = 95);

}  // namespace lf
