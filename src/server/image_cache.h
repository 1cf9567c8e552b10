// Internal to src/server: one event loop's side of the shared TileStore (tile_store.h): the
// views its frames read, its reader index in the store's reclamation scheme, and its hit and
// miss counts. Tiles are decoded on first use by whichever loop needs them first, once for the
// whole server, so a frame pays only for the tiles of its footprint no loop has decoded yet.
#pragma once

#include <cstdint>
#include <vector>

#include "codec/jpeg.h"
#include "common/image.h"
#include "dataset/dataset.h"
#include "render/footprint.h"
#include "render/light_field.h"
#include "server/tile_store.h"

namespace lf::server {

class ImageCache {
 public:
  ImageCache(TileStore& store, int reader) : store_(store), reader_(reader) {}

  // A light field holding at least every tile of `footprint` decoded; tiles outside it are null.
  // The pointers stay valid until end_job() (the loop calls it after each job); the view is the
  // cache's own, its storage reused from frame to frame. Not for datasets rendered from their
  // mapping (renders_from_mapping: they are always complete()).
  const TiledLightFieldView& view(int dataset_id, const Dataset& dataset,
                                  const Footprint& footprint, JpegCodec& codec);

  // Whether the dataset's whole light field is (to be) kept: it is served from its mapping (raw,
  // untiled), or its decoded images take at most half the store. Once all of it is decoded
  // (complete()), frames need no footprint, whose per-pixel walk costs about twice the render
  // itself; until then they take their footprint's tiles while one loop builds the whole between
  // requests (build_more()).
  bool holds_whole(int dataset_id, const Dataset& dataset) const;
  bool complete(int dataset_id, const Dataset& dataset) const;
  // Whether this loop is to build the dataset's whole (true once per dataset, for one loop).
  bool claim_whole(int dataset_id) { return store_.claim_whole(dataset_id); }
  // Decodes up to `max_tiles` more tiles into the whole this loop claimed; true when it is done.
  bool build_more(int dataset_id, JpegCodec& codec, int max_tiles);
  // Every image of a complete dataset; valid for as long as the server runs.
  const LightFieldView& whole(int dataset_id, const Dataset& dataset);
  // For a complete dataset with depth maps (not one rendered from its mapping): its disparity
  // maps, decoded on this loop if no loop has (TileStore::build_depth); then depth_view() is its
  // whole with them, valid for as long as the server runs.
  DepthState build_depth(int dataset_id) { return store_.build_depth(reader_, dataset_id); }
  const LightFieldView& depth_view(int dataset_id) const { return store_.depth(dataset_id)->view; }

  // A rectangle of one camera image, copied out of its decoded tiles into `out` (resized).
  void cut(int dataset_id, const Dataset& dataset, int camera, const TileRect& rect, Image& out,
           JpegCodec& codec);

  // The loop's safe point: no pointer a view gave is used any more.
  void end_job() { store_.leave(reader_); }

  std::uint64_t hits() const { return hits_; }      // tiles found decoded
  std::uint64_t misses() const { return misses_; }  // tiles decoded
  TileStore& store() { return store_; }

 private:
  // A tile's pixels, decoded by this loop if no loop has yet.
  const std::uint8_t* tile(int dataset_id, int camera, int tile, JpegCodec& codec);

  TileStore& store_;
  int reader_;
  std::uint64_t hits_ = 0, misses_ = 0;
  TiledLightFieldView view_;  // what view() returns
  LightFieldView mapped_;     // what whole() returns for a dataset rendered from its mapping
};

// Raw datasets stored whole are rendered straight from the mapping: no decoding, no cache.
inline bool renders_from_mapping(const Dataset& d) {
  return d.spec().encoding == Encoding::kRaw && !d.tiled();
}

}  // namespace lf::server
