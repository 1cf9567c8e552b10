// The on-demand client's cache of decoded tiles (whole images are one tile each when a dataset
// is stored untiled), of the images and, for the depth-corrected scheme, of the disparity maps:
// least recently used out first, capacity in bytes of decoded values. It keeps the tile tables
// the renderer reads, and counts hits, misses and how prefetched tiles fared.
#pragma once

#include <cstdint>
#include <list>
#include <unordered_map>
#include <vector>

#include "render/light_field.h"
#include "render/tiles.h"

namespace lf::client {

struct CacheCounters {
  std::uint64_t hits = 0;        // demanded tiles found in the cache
  std::uint64_t misses = 0;      // demanded tiles that had to be fetched
  std::uint64_t prefetched = 0;  // tiles inserted by prefetch
  std::uint64_t prefetch_used =
      0;  // prefetched tiles later demanded (in the cache or still arriving)
  std::uint64_t prefetch_wasted = 0;  // prefetched tiles evicted before any demand
};

// Which raster of a camera a cached tile is of.
enum class TileLayer { kImage = 0, kDisparity = 1 };

class TileCache {
 public:
  // `disparity_maps`: whether it holds disparity tiles too (the view's disparity_tiles table).
  TileCache(const SlabGeometry& geometry, const TileGrid& grid, std::size_t capacity_bytes,
            bool disparity_maps = false);

  // Starts a frame: tiles touched from now on are kept until the next frame starts.
  void begin_frame() { ++frame_; }
  // A demanded tile: true (and counted as a hit, marking it recently used) if cached. Sets
  // `was_prefetched` when this is the first demand of a prefetched tile.
  bool demand(int camera, int tile, bool& was_prefetched, TileLayer layer = TileLayer::kImage);
  bool contains(int camera, int tile, TileLayer layer = TileLayer::kImage) const {
    return entries_.count(key(camera, tile, layer)) != 0;
  }
  // A tile's number among every tile of both layers: image tiles first, then disparity tiles, each
  // in the renderer's table order.
  std::size_t key(int camera, int tile, TileLayer layer = TileLayer::kImage) const {
    return (layer == TileLayer::kDisparity ? per_layer_ : 0) +
           static_cast<std::size_t>(camera) * grid_.count() + tile;
  }
  // Stores a decoded tile (grid.rect(tile) sized RGB8). Demanded inserts count as misses.
  void insert(int camera, int tile, std::vector<std::uint8_t> pixels, bool prefetched);
  // Stores a disparity tile (grid.rect(tile) sized; render/depth_map.h's values).
  void insert_disparities(int camera, int tile, std::vector<float> values, bool prefetched);

  const TiledLightFieldView& view() const { return view_; }
  const CacheCounters& counters() const { return counters_; }
  std::size_t bytes() const { return bytes_; }
  std::size_t capacity() const { return capacity_; }
  // A demanded tile whose prefetch request is still in flight: awaited, and counted as used.
  void count_late_prefetch() {
    ++counters_.prefetched;
    ++counters_.prefetch_used;
  }
  // Prefetched tiles never demanded count as wasted when the cache goes (end of a run).
  void finish();

 private:
  struct Entry {
    std::vector<std::uint8_t> pixels;  // an image tile's
    std::vector<float> disparities;    // a disparity tile's
    std::size_t bytes() const { return pixels.size() + sizeof(float) * disparities.size(); }
    std::list<std::size_t>::iterator lru;
    std::uint64_t frame = 0;
    bool prefetched_unused = false;
  };
  void evict_for(std::size_t incoming);
  void insert_entry(std::size_t key, Entry entry, bool prefetched);

  TileGrid grid_;
  std::size_t per_layer_;  // tiles of one layer: cameras x tiles per image
  std::size_t capacity_;
  std::size_t bytes_ = 0;
  std::uint64_t frame_ = 0;
  std::unordered_map<std::size_t, Entry> entries_;
  std::list<std::size_t> lru_;  // most recent first
  TiledLightFieldView view_;    // its tile table points into entries_
  CacheCounters counters_;
};

}  // namespace lf::client
