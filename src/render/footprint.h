// A frame's footprint: the camera images, and the tiles of them, whose pixels the renderer
// reads with non-zero weight for one view. It is exact (rendering with only these tiles loaded
// gives the same pixels) and minimal (nothing read with weight zero), because it is computed by
// the renderer's own per-pixel code (for the pixels it must look at). On-demand clients fetch
// exactly this set.
#pragma once

#include <cstdint>
#include <vector>

#include "render/depth_map.h"
#include "render/geometry.h"
#include "render/scheme.h"
#include "render/tiles.h"

namespace lf {

struct TileId {
  int camera = 0;  // SlabGeometry::camera_index(j, k)
  int tile = 0;    // TileGrid numbering
  friend constexpr bool operator==(TileId, TileId) = default;
};

class Footprint {
 public:
  Footprint() = default;
  Footprint(int cameras, TileGrid grid)
      : grid_(grid), cameras_(cameras), flags_(static_cast<std::size_t>(cameras) * grid.count()) {}

  // Empty, for `cameras` images of `grid`, keeping the storage it has.
  void reset(int cameras, TileGrid grid);

  const TileGrid& grid() const { return grid_; }
  int cameras() const { return cameras_; }

  void add(int camera, int tile) { flags_[index(camera, tile)] = 1; }
  void add(const Footprint& other);  // union; the grids must match
  bool contains(int camera, int tile) const { return flags_[index(camera, tile)] != 0; }
  bool contains_image(int camera) const;

  std::vector<int> images() const;    // cameras with at least one tile, ascending
  std::vector<TileId> tiles() const;  // ascending by camera, then tile
  int image_count() const;
  int tile_count() const;
  bool empty() const { return tile_count() == 0; }

 private:
  std::size_t index(int camera, int tile) const {
    return static_cast<std::size_t>(camera) * grid_.count() + tile;
  }
  TileGrid grid_;
  int cameras_ = 0;
  std::vector<std::uint8_t> flags_;
};

inline constexpr int kDefaultTileSize = 64;

// Computed row by row from the geometry (footprint.cpp says how): the renderer's taps of a few
// pixels per row, each standing for a run of pixels whose cells provably do not change, and of the
// pixels near where they may. Throws lf::Error for an invalid geometry or viewer.
Footprint compute_footprint(const SlabGeometry& geometry, const Viewer& viewer, Scheme scheme,
                            int tile_size = kDefaultTileSize);
// The same into `out`, whose storage is reused: a caller computing one footprint per frame
// allocates nothing once it has seen its largest.
void compute_footprint(const SlabGeometry& geometry, const Viewer& viewer, Scheme scheme,
                       int tile_size, Footprint& out);
// The depth-corrected scheme's footprint for disparity maps whose values lie in `range`: every
// image tile and every disparity-map tile the frame can read (one set names both), whatever the
// maps hold within the range. A superset of what a frame with given maps reads; exact in that
// rendering with only these tiles loaded gives the same pixels. Throws lf::Error for an invalid
// geometry, viewer or range (NaN, low > high). depth_footprint.cpp says how.
void compute_depth_footprint(const SlabGeometry& geometry, const Viewer& viewer,
                             DisparityRange range, int tile_size, Footprint& out);
// The same set from the renderer's taps of every output pixel: the reference compute_footprint is
// tested against, and the cost it is measured against.
void walk_footprint(const SlabGeometry& geometry, const Viewer& viewer, Scheme scheme,
                    int tile_size, Footprint& out);

}  // namespace lf
