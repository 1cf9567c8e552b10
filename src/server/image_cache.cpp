#include "server/image_cache.h"

namespace lf::server {

ImageCache::Entry& ImageCache::entry(int dataset_id, const Dataset& dataset, int camera) {
  const std::uint64_t key = (static_cast<std::uint64_t>(dataset_id) << 32) | static_cast<std::uint32_t>(camera);
  auto it = entries_.find(key);
  if (it == entries_.end()) {
    const SlabGeometry& g = dataset.geometry();
    evict_for(g.image_bytes());
    lru_.push_front(key);
    Entry e;
    e.raster = Image(g.image_width, g.image_height);
    e.decoded.assign(static_cast<std::size_t>(dataset.tile_grid().count()), 0);
    e.lru = lru_.begin();
    bytes_ += g.image_bytes();
    it = entries_.emplace(key, std::move(e)).first;
  } else {
    lru_.splice(lru_.begin(), lru_, it->second.lru);
  }
  it->second.frame = frame_;
  return it->second;
}

void ImageCache::ensure_tile(Entry& e, const Dataset& dataset, int camera, int tile, JpegCodec& codec) {
  if (e.decoded[static_cast<std::size_t>(tile)]) {
    ++hits_;
    return;
  }
  dataset.decode_tile_into(camera, tile, e.raster.pixels.data(), codec);
  e.decoded[static_cast<std::size_t>(tile)] = 1;
  ++misses_;
}

void ImageCache::evict_for(std::size_t incoming) {
  // Oldest first, skipping entries the current frame uses.
  auto it = lru_.end();
  while (bytes_ + incoming > capacity_ && it != lru_.begin()) {
    --it;
    auto found = entries_.find(*it);
    if (found->second.frame == frame_) continue;
    bytes_ -= found->second.raster.pixels.size();
    entries_.erase(found);
    it = lru_.erase(it);
  }
}

LightFieldView ImageCache::view(int dataset_id, const Dataset& dataset, const Footprint& footprint, JpegCodec& codec) {
  const SlabGeometry& g = dataset.geometry();
  LightFieldView view{g, std::vector<const std::uint8_t*>(static_cast<std::size_t>(g.camera_count()), nullptr)};
  ++frame_;
  if (renders_from_mapping(dataset)) {
    for (const int camera : footprint.images()) view.images[static_cast<std::size_t>(camera)] = dataset.tile_bytes(camera, 0).data();
    return view;
  }
  int current = -1;
  Entry* e = nullptr;
  for (const TileId id : footprint.tiles()) {
    if (id.camera != current) {
      current = id.camera;
      e = &entry(dataset_id, dataset, id.camera);
      view.images[static_cast<std::size_t>(id.camera)] = e->raster.pixels.data();
    }
    ensure_tile(*e, dataset, id.camera, id.tile, codec);
  }
  return view;
}

const std::uint8_t* ImageCache::raster(int dataset_id, const Dataset& dataset, int camera, const std::vector<int>& tiles,
                                       JpegCodec& codec) {
  ++frame_;
  Entry& e = entry(dataset_id, dataset, camera);
  for (const int tile : tiles) ensure_tile(e, dataset, camera, tile, codec);
  return e.raster.pixels.data();
}

}  // namespace lf::server
