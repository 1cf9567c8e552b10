// Reading and writing image files by content (PNG or JPEG signature) and by extension.
#pragma once

#include <filesystem>

#include "common/image.h"

namespace lf {

// Reads a PNG or JPEG file; the error names the file.
Image read_image_file(const std::filesystem::path& path);
// Writes atomically, as PNG for ".png" and JPEG (the given quality, 4:4:4) for ".jpg"/".jpeg".
void write_image_file(const std::filesystem::path& path, const Image& image, int jpeg_quality = 95);

}  // namespace lf
