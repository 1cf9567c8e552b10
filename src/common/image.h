// An 8-bit RGB raster: rows top to bottom, pixels left to right, 3 bytes per pixel, no padding.
// Camera images, tiles and rendered framebuffers all use it.
#pragma once

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

namespace lf {

struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
  friend constexpr bool operator==(Rgb8, Rgb8) = default;
};

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  // width * height * 3

  Image() = default;
  Image(int w, int h) : width(w), height(h), pixels(static_cast<std::size_t>(w) * h * 3) {}

  std::size_t row_bytes() const { return static_cast<std::size_t>(width) * 3; }
  std::uint8_t* row(int y) { return pixels.data() + row_bytes() * static_cast<std::size_t>(y); }
  const std::uint8_t* row(int y) const {
    return pixels.data() + row_bytes() * static_cast<std::size_t>(y);
  }
  Rgb8 at(int x, int y) const {
    const std::uint8_t* p = row(y) + 3 * x;
    return {p[0], p[1], p[2]};
  }
  void set(int x, int y, Rgb8 c) {
    std::uint8_t* p = row(y) + 3 * x;
    p[0] = c.r;
    p[1] = c.g;
    p[2] = c.b;
  }
};

// Copies the w x h rectangle at (x, y) of `src` into a new image.
inline Image crop(const Image& src, int x, int y, int w, int h) {
  Image out(w, h);
  for (int r = 0; r < h; ++r) {
    const std::uint8_t* from = src.row(y + r) + 3 * x;
    std::copy(from, from + out.row_bytes(), out.row(r));
  }
  return out;
}

// Copies `tile` into `dst` with its top-left corner at (x, y).
inline void paste(Image& dst, const Image& tile, int x, int y) {
  for (int r = 0; r < tile.height; ++r) {
    std::copy(tile.row(r), tile.row(r) + tile.row_bytes(), dst.row(y + r) + 3 * x);
  }
}

}  // namespace lf
