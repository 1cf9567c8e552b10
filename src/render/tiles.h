// Images cut into square tiles, numbered row by row from the top-left; tiles on the right and
// bottom edges are smaller when the tile size does not divide the image. Datasets store tiles
// with this numbering and footprints name them with it.
#pragma once

#include <algorithm>
#include <vector>

#include "common/error.h"

namespace lf {

struct TileRect {
  int x = 0, y = 0, width = 0, height = 0;
  friend constexpr bool operator==(TileRect, TileRect) = default;
};

class TileGrid {
 public:
  TileGrid() = default;
  TileGrid(int image_width, int image_height, int tile_size)
      : image_width_(image_width), image_height_(image_height), tile_size_(tile_size) {
    if (tile_size < 1) throw Error("tile size must be at least 1");
    tiles_x_ = (image_width + tile_size - 1) / tile_size;
    tiles_y_ = (image_height + tile_size - 1) / tile_size;
  }

  int tile_size() const { return tile_size_; }
  int tiles_x() const { return tiles_x_; }
  int tiles_y() const { return tiles_y_; }
  int count() const { return tiles_x_ * tiles_y_; }
  int tile_at(int x, int y) const { return (y / tile_size_) * tiles_x_ + x / tile_size_; }
  TileRect rect(int tile) const {
    const int x = (tile % tiles_x_) * tile_size_;
    const int y = (tile / tiles_x_) * tile_size_;
    return {x, y, std::min(tile_size_, image_width_ - x), std::min(tile_size_, image_height_ - y)};
  }
  // The tiles a rectangle of the image overlaps, in tile order.
  std::vector<int> tiles_overlapping(const TileRect& r) const {
    std::vector<int> tiles;
    if (r.width <= 0 || r.height <= 0) return tiles;
    for (int ty = r.y / tile_size_; ty <= (r.y + r.height - 1) / tile_size_ && ty < tiles_y_;
         ++ty) {
      for (int tx = r.x / tile_size_; tx <= (r.x + r.width - 1) / tile_size_ && tx < tiles_x_;
           ++tx) {
        tiles.push_back(ty * tiles_x_ + tx);
      }
    }
    return tiles;
  }

 private:
  int image_width_ = 0, image_height_ = 0, tile_size_ = 1;
  int tiles_x_ = 0, tiles_y_ = 0;
};

}  // namespace lf
