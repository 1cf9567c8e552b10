#include "server/image_cache.h"

#include <algorithm>

namespace lf::server {

const std::uint8_t* ImageCache::tile(int dataset_id, int camera, int tile, JpegCodec& codec) {
  store_.enter(reader_);
  if (const std::uint8_t* pixels = store_.find(reader_, dataset_id, camera, tile)) {
    ++hits_;
    return pixels;
  }
  bool decoded = false;
  const std::uint8_t* pixels = store_.decode(reader_, dataset_id, camera, tile, codec, decoded);
  // A tile another loop published while this one decoded it counts as a hit: it was there.
  ++(decoded ? misses_ : hits_);
  return pixels;
}

const TiledLightFieldView& ImageCache::view(int dataset_id, const Dataset& dataset,
                                            const Footprint& footprint, JpegCodec& codec) {
  const SlabGeometry& g = dataset.geometry();
  const TileGrid& grid = dataset.tile_grid();
  view_.geometry = g;
  view_.grid = grid;
  view_.tiles.assign(static_cast<std::size_t>(g.camera_count()) * grid.count(), nullptr);
  // The footprint's flags are walked in place (not its tiles() list, which a frame would
  // allocate).
  for (int camera = 0; camera < footprint.cameras(); ++camera) {
    for (int t = 0; t < grid.count(); ++t) {
      if (!footprint.contains(camera, t)) continue;
      view_.tiles[static_cast<std::size_t>(camera) * grid.count() + t] =
          tile(dataset_id, camera, t, codec);
    }
  }
  return view_;
}

bool ImageCache::holds_whole(int dataset_id, const Dataset& dataset) const {
  return renders_from_mapping(dataset) || store_.may_hold_whole(dataset_id);
}

bool ImageCache::complete(int dataset_id, const Dataset& dataset) const {
  return renders_from_mapping(dataset) || store_.whole(dataset_id) != nullptr;
}

bool ImageCache::build_more(int dataset_id, JpegCodec& codec, int max_tiles) {
  return store_.build_whole(reader_, dataset_id, codec, max_tiles, misses_);
}

const LightFieldView& ImageCache::whole(int dataset_id, const Dataset& dataset) {
  if (const WholeLightField* w = store_.whole(dataset_id)) return w->view;
  const SlabGeometry& g = dataset.geometry();
  mapped_.geometry = g;
  mapped_.images.resize(static_cast<std::size_t>(g.camera_count()));
  for (int camera = 0; camera < g.camera_count(); ++camera)
    mapped_.images[static_cast<std::size_t>(camera)] = dataset.tile_bytes(camera, 0).data();
  return mapped_;
}

void ImageCache::cut(int dataset_id, const Dataset& dataset, int camera, const TileRect& rect,
                     Image& out, JpegCodec& codec) {
  const SlabGeometry& g = dataset.geometry();
  if (out.width != rect.width || out.height != rect.height) out = Image(rect.width, rect.height);
  if (complete(dataset_id, dataset)) {
    const std::uint8_t* raster =
        whole(dataset_id, dataset).images[static_cast<std::size_t>(camera)];
    const std::size_t pitch = static_cast<std::size_t>(g.image_width) * 3;
    for (int y = 0; y < rect.height; ++y) {
      const std::uint8_t* from =
          raster + (rect.y + y) * pitch + static_cast<std::size_t>(rect.x) * 3;
      std::copy(from, from + out.row_bytes(), out.row(y));
    }
    return;
  }
  // Each overlapping tile's part of the rectangle, row by row.
  const TileGrid& grid = dataset.tile_grid();
  for (const int t : grid.tiles_overlapping(rect)) {
    const std::uint8_t* pixels = tile(dataset_id, camera, t, codec);
    const TileRect r = grid.rect(t);
    const int x0 = std::max(r.x, rect.x), x1 = std::min(r.x + r.width, rect.x + rect.width);
    const int y0 = std::max(r.y, rect.y), y1 = std::min(r.y + r.height, rect.y + rect.height);
    const std::size_t pitch = static_cast<std::size_t>(r.width) * 3;
    for (int y = y0; y < y1; ++y) {
      const std::uint8_t* from = pixels + static_cast<std::size_t>(y - r.y) * pitch +
                                 static_cast<std::size_t>(x0 - r.x) * 3;
      std::copy(from, from + static_cast<std::size_t>(x1 - x0) * 3,
                out.row(y - rect.y) + static_cast<std::size_t>(x0 - rect.x) * 3);
    }
  }
}

}  // namespace lf::server
