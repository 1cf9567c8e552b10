#include "client/tile_cache.h"

#include "common/error.h"

namespace lf::client {

TileCache::TileCache(const SlabGeometry& geometry, const TileGrid& grid, std::size_t capacity_bytes,
                     bool disparity_maps)
    : grid_(grid),
      per_layer_(static_cast<std::size_t>(geometry.camera_count()) * grid.count()),
      capacity_(capacity_bytes),
      view_{geometry, grid, std::vector<const std::uint8_t*>(per_layer_, nullptr)} {
  if (disparity_maps) view_.disparity_tiles.assign(per_layer_, nullptr);
}

bool TileCache::demand(int camera, int tile, bool& was_prefetched, TileLayer layer) {
  was_prefetched = false;
  const auto it = entries_.find(key(camera, tile, layer));
  if (it == entries_.end()) {
    ++counters_.misses;
    return false;
  }
  Entry& e = it->second;
  lru_.splice(lru_.begin(), lru_, e.lru);
  e.frame = frame_;
  ++counters_.hits;
  if (e.prefetched_unused) {
    e.prefetched_unused = false;
    was_prefetched = true;
    ++counters_.prefetch_used;
  }
  return true;
}

void TileCache::evict_for(std::size_t incoming) {
  auto it = lru_.end();
  while (bytes_ + incoming > capacity_ && it != lru_.begin()) {
    --it;
    const auto found = entries_.find(*it);
    if (found->second.frame == frame_) continue;  // the current frame reads it
    if (found->second.prefetched_unused) ++counters_.prefetch_wasted;
    bytes_ -= found->second.bytes();
    if (*it < per_layer_) {
      view_.tiles[*it] = nullptr;
    } else {
      view_.disparity_tiles[*it - per_layer_] = nullptr;
    }
    entries_.erase(found);
    it = lru_.erase(it);
  }
}

void TileCache::insert(int camera, int tile, std::vector<std::uint8_t> pixels, bool prefetched) {
  Entry e;
  e.pixels = std::move(pixels);
  insert_entry(key(camera, tile), std::move(e), prefetched);
}

void TileCache::insert_disparities(int camera, int tile, std::vector<float> values,
                                   bool prefetched) {
  if (view_.disparity_tiles.empty()) throw Error("this tile cache holds no disparity maps");
  Entry e;
  e.disparities = std::move(values);
  insert_entry(key(camera, tile, TileLayer::kDisparity), std::move(e), prefetched);
}

void TileCache::insert_entry(std::size_t key, Entry e, bool prefetched) {
  if (entries_.count(key) != 0) return;  // a prefetch and a demand crossed: keep the first
  evict_for(e.bytes());
  lru_.push_front(key);
  e.lru = lru_.begin();
  e.frame = prefetched ? 0 : frame_;
  e.prefetched_unused = prefetched;
  bytes_ += e.bytes();
  if (key < per_layer_) {
    view_.tiles[key] = e.pixels.data();
  } else {
    view_.disparity_tiles[key - per_layer_] = e.disparities.data();
  }
  entries_.emplace(key, std::move(e));
  if (prefetched) ++counters_.prefetched;
}

void TileCache::finish() {
  for (auto& [key, e] : entries_) {
    if (e.prefetched_unused) {
      ++counters_.prefetch_wasted;
      e.prefetched_unused = false;
    }
  }
}

}  // namespace lf::client
