#include "client/tile_cache.h"

#include "testing/testing.h"

namespace lf::client {
namespace {

SlabGeometry geometry() {
  SlabGeometry g;
  g.cameras_u = 3;
  g.cameras_v = 2;
  g.image_width = 32;
  g.image_height = 16;
  return g;
}

std::vector<std::uint8_t> tile_pixels(std::uint8_t value) {
  return std::vector<std::uint8_t>(16 * 16 * 3, value);
}

TEST_CASE("least recently used tiles go first, never the current frame's") {
  const SlabGeometry g = geometry();
  const TileGrid grid(32, 16, 16);  // two tiles per image, 768 bytes each
  TileCache cache(g, grid, 3 * 768);
  bool prefetched = false;
  cache.begin_frame();
  cache.insert(0, 0, tile_pixels(1), false);
  cache.insert(0, 1, tile_pixels(2), false);
  cache.insert(1, 0, tile_pixels(3), false);
  CHECK(cache.bytes() == 3 * 768);
  CHECK(cache.view().tiles[0] != nullptr);
  CHECK(cache.view().tiles[0][0] == 1);
  // A new frame uses (0,0); inserting a fourth tile evicts (0,1), the least recent.
  cache.begin_frame();
  CHECK(cache.demand(0, 0, prefetched));
  cache.insert(2, 1, tile_pixels(4), false);
  CHECK(cache.contains(0, 0));
  CHECK_FALSE(cache.contains(0, 1));
  CHECK(cache.view().tiles[1] == nullptr);
  CHECK(cache.bytes() == 3 * 768);
  // Everything in this frame: the cache overflows rather than drop what the frame reads.
  CHECK(cache.demand(1, 0, prefetched));
  CHECK(cache.demand(2, 1, prefetched));
  cache.insert(1, 1, tile_pixels(5), false);
  CHECK(cache.bytes() == 4 * 768);
  CHECK(cache.counters().hits == 3);
}

TEST_CASE("prefetched tiles count as used on first demand, wasted if never demanded") {
  const SlabGeometry g = geometry();
  const TileGrid grid(32, 16, 16);
  TileCache cache(g, grid, 2 * 768);
  bool prefetched = false;
  cache.begin_frame();
  CHECK_FALSE(cache.demand(0, 0, prefetched));
  CHECK(cache.counters().misses == 1);
  cache.insert(0, 0, tile_pixels(1), false);
  cache.insert(5, 1, tile_pixels(2), true);
  cache.begin_frame();
  CHECK(cache.demand(5, 1, prefetched));
  CHECK(prefetched);
  CHECK(cache.demand(5, 1, prefetched));
  CHECK_FALSE(prefetched);                   // only the first demand counts
  cache.insert(3, 0, tile_pixels(3), true);  // evicts (0,0): not used this frame
  cache.begin_frame();
  cache.insert(4, 0, tile_pixels(4), true);  // evicts (5,1), used last frame
  cache.finish();
  const CacheCounters& c = cache.counters();
  CHECK(c.prefetched == 3);
  CHECK(c.prefetch_used == 1);
  CHECK(c.prefetch_wasted == 2);
}

}  // namespace
}  // namespace lf::client
