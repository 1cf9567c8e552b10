// Internal to src/server: decoded camera images for rendering, one cache per event loop (so no
// locks), least recently used out first, capacity in bytes. Tiles are decoded on first use, so a
// frame pays only for the tiles of its footprint it has not seen yet.
#pragma once

#include <cstdint>
#include <list>
#include <unordered_map>
#include <vector>

#include "codec/jpeg.h"
#include "common/image.h"
#include "dataset/dataset.h"
#include "render/footprint.h"
#include "render/light_field.h"

namespace lf::server {

class ImageCache {
 public:
  explicit ImageCache(std::size_t capacity_bytes) : capacity_(capacity_bytes) {}

  // A light field holding at least every tile of `footprint` decoded; images outside it are null.
  // The pointers stay valid until the next view() or raster() call on this cache. Images of the
  // current frame are never evicted while it is built (the cache may exceed its capacity for a
  // frame whose footprint alone is larger).
  // The view is the cache's own, its storage reused from frame to frame.
  const LightFieldView& view(int dataset_id, const Dataset& dataset, const Footprint& footprint,
                             JpegCodec& codec);

  // Whether the cache keeps the dataset's whole light field: it is served from its mapping (raw,
  // untiled), or its decoded images take at most a quarter of this cache. Once all of it is
  // decoded (complete()), frames need no footprint, whose per-pixel walk costs about twice the
  // render itself; until then they take their footprint's tiles while decode_more() fills in the
  // rest between requests.
  bool holds_whole(const Dataset& dataset) const;
  bool complete(int dataset_id, const Dataset& dataset) const;
  // Decodes up to `max_tiles` tiles of the dataset not decoded yet; true when none is left.
  bool decode_more(int dataset_id, const Dataset& dataset, JpegCodec& codec, int max_tiles);
  // Every image of a complete dataset; same validity as view().
  const LightFieldView& whole(int dataset_id, const Dataset& dataset);

  // One camera's raster with (at least) the given tiles decoded; same validity as view().
  const std::uint8_t* raster(int dataset_id, const Dataset& dataset, int camera,
                             const std::vector<int>& tiles, JpegCodec& codec);

  std::uint64_t hits() const { return hits_; }      // tiles found decoded
  std::uint64_t misses() const { return misses_; }  // tiles decoded
  std::size_t bytes() const { return bytes_; }
  std::size_t capacity() const { return capacity_; }

 private:
  struct Entry {
    int dataset_id = 0;
    Image raster;
    std::vector<std::uint8_t> decoded;  // per tile
    std::uint64_t frame = 0;            // last frame that used it
    std::list<std::uint64_t>::iterator lru;
  };
  Entry& entry(int dataset_id, const Dataset& dataset, int camera);
  void ensure_tile(Entry& e, const Dataset& dataset, int camera, int tile, JpegCodec& codec);
  void evict_for(std::size_t incoming);

  std::size_t capacity_;
  std::size_t bytes_ = 0;
  std::uint64_t frame_ = 0;
  std::uint64_t hits_ = 0, misses_ = 0;
  std::unordered_map<std::uint64_t, Entry> entries_;
  std::unordered_map<int, std::size_t>
      decoded_tiles_;             // per dataset: whole() has nothing to decode at all of them
  std::list<std::uint64_t> lru_;  // most recent first
  LightFieldView view_;           // what view() and whole() return
};

// Raw datasets stored whole are rendered straight from the mapping: no decoding, no cache.
inline bool renders_from_mapping(const Dataset& d) {
  return d.spec().encoding == Encoding::kRaw && !d.tiled();
}

}  // namespace lf::server
