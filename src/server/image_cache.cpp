#include "server/image_cache.h"

#include <algorithm>

namespace lf::server {

ImageCache::Entry& ImageCache::entry(int dataset_id, const Dataset& dataset, int camera) {
  const std::uint64_t key =
      (static_cast<std::uint64_t>(dataset_id) << 32) | static_cast<std::uint32_t>(camera);
  auto it = entries_.find(key);
  if (it == entries_.end()) {
    const SlabGeometry& g = dataset.geometry();
    evict_for(g.image_bytes());
    lru_.push_front(key);
    Entry e;
    e.dataset_id = dataset_id;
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

void ImageCache::ensure_tile(Entry& e, const Dataset& dataset, int camera, int tile,
                             JpegCodec& codec) {
  if (e.decoded[static_cast<std::size_t>(tile)]) {
    ++hits_;
    return;
  }
  dataset.decode_tile_into(camera, tile, e.raster.pixels.data(), codec);
  e.decoded[static_cast<std::size_t>(tile)] = 1;
  ++decoded_tiles_[e.dataset_id];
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
    decoded_tiles_[found->second.dataset_id] -= static_cast<std::size_t>(
        std::count(found->second.decoded.begin(), found->second.decoded.end(), 1));
    entries_.erase(found);
    it = lru_.erase(it);
  }
}

const LightFieldView& ImageCache::view(int dataset_id, const Dataset& dataset,
                                       const Footprint& footprint, JpegCodec& codec) {
  const SlabGeometry& g = dataset.geometry();
  view_.geometry = g;
  view_.images.assign(static_cast<std::size_t>(g.camera_count()), nullptr);
  ++frame_;
  // The footprint's flags are walked in place (not its images() or tiles() lists, which a frame
  // would allocate).
  if (renders_from_mapping(dataset)) {
    for (int camera = 0; camera < footprint.cameras(); ++camera) {
      if (footprint.contains_image(camera))
        view_.images[static_cast<std::size_t>(camera)] = dataset.tile_bytes(camera, 0).data();
    }
    return view_;
  }
  for (int camera = 0; camera < footprint.cameras(); ++camera) {
    Entry* e = nullptr;
    for (int tile = 0; tile < footprint.grid().count(); ++tile) {
      if (!footprint.contains(camera, tile)) continue;
      if (e == nullptr) {
        e = &entry(dataset_id, dataset, camera);
        view_.images[static_cast<std::size_t>(camera)] = e->raster.pixels.data();
      }
      ensure_tile(*e, dataset, camera, tile, codec);
    }
  }
  return view_;
}

bool ImageCache::holds_whole(const Dataset& dataset) const {
  const SlabGeometry& g = dataset.geometry();
  return renders_from_mapping(dataset) ||
         static_cast<std::size_t>(g.camera_count()) * g.image_bytes() <= capacity_ / 4;
}

bool ImageCache::complete(int dataset_id, const Dataset& dataset) const {
  if (renders_from_mapping(dataset)) return true;
  const auto found = decoded_tiles_.find(dataset_id);
  return found != decoded_tiles_.end() &&
         found->second == static_cast<std::size_t>(dataset.geometry().camera_count()) *
                              dataset.tile_grid().count();
}

bool ImageCache::decode_more(int dataset_id, const Dataset& dataset, JpegCodec& codec,
                             int max_tiles) {
  if (complete(dataset_id, dataset)) return true;
  const int tiles = dataset.tile_grid().count();
  int decoded = 0;
  for (int camera = 0; camera < dataset.geometry().camera_count() && decoded < max_tiles;
       ++camera) {
    Entry& e = entry(dataset_id, dataset, camera);
    for (int tile = 0; tile < tiles && decoded < max_tiles; ++tile) {
      if (e.decoded[static_cast<std::size_t>(tile)]) continue;
      ensure_tile(e, dataset, camera, tile, codec);
      ++decoded;
    }
  }
  return complete(dataset_id, dataset);
}

const LightFieldView& ImageCache::whole(int dataset_id, const Dataset& dataset) {
  const SlabGeometry& g = dataset.geometry();
  view_.geometry = g;
  view_.images.assign(static_cast<std::size_t>(g.camera_count()), nullptr);
  ++frame_;
  // A frame only marks its images used (no tile is looked at, and none counts as a hit: the
  // frame reads what it reads, not every tile).
  for (int camera = 0; camera < g.camera_count(); ++camera) {
    view_.images[static_cast<std::size_t>(camera)] =
        renders_from_mapping(dataset) ? dataset.tile_bytes(camera, 0).data()
                                      : entry(dataset_id, dataset, camera).raster.pixels.data();
  }
  return view_;
}

const std::uint8_t* ImageCache::raster(int dataset_id, const Dataset& dataset, int camera,
                                       const std::vector<int>& tiles, JpegCodec& codec) {
  ++frame_;
  Entry& e = entry(dataset_id, dataset, camera);
  for (const int tile : tiles) ensure_tile(e, dataset, camera, tile, codec);
  return e.raster.pixels.data();
}

}  // namespace lf::server
