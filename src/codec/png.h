// PNG files through libpng's simplified API (RGB8 only; other PNG formats are converted on read).
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "common/image.h"

namespace lf {

std::vector<std::uint8_t> encode_png(const Image& image);
Image decode_png(std::span<const std::uint8_t> png);

}  // namespace lf
