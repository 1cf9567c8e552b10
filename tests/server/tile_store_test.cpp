// The server's shared store of decoded tiles (src/server/tile_store.h) and each loop's side of it
// (image_cache.h): one decoded copy for every loop, the bound in bytes, eviction while other
// loops render (this suite also runs under ThreadSanitizer, so the data is small), and a served
// light field that fits staying in the cache.
#include <atomic>
#include <cmath>
#include <numbers>
#include <thread>

#include "convert/convert.h"
#include "dataset/dataset.h"
#include "dataset/decoded.h"
#include "render/render.h"
#include "server/catalog.h"
#include "server/image_cache.h"
#include "server/tile_store.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace fs = std::filesystem;
namespace proto = protocol;
using server::ImageCache;
using server::TileStore;
using testing::as;

// The test datasets, "tiled" (index 0: 20 cameras of 12 tiles, 768 bytes each decoded, 180 KiB
// in all) in a catalog.
struct Datasets {
  testing::TempDir dir;
  server::Catalog catalog;
  Datasets() {
    testing::write_test_datasets(dir.path());
    catalog.add("tiled", std::make_unique<Dataset>(Dataset::open(dir / "tiled")));
  }
  const Dataset& tiled() const { return *catalog.at(0).dataset; }
  std::size_t decoded_bytes() const {
    return static_cast<std::size_t>(tiled().geometry().camera_count()) *
           tiled().geometry().image_bytes();
  }
};

// Viewpoints around the slab's middle, different enough that footprints differ.
Viewer viewer_at(const SlabGeometry& g, int i, int size = 24) {
  const double angle = 2 * std::numbers::pi * (i % 16) / 16.0;
  const double radius = 0.2 + 0.6 * ((i / 16) % 3);
  return default_viewer(g, {radius * std::cos(angle), 0.6 * radius * std::sin(angle), 6}, size,
                        size);
}

Footprint footprint_of(const Dataset& d, const Viewer& v) {
  return compute_footprint(d.geometry(), v, Scheme::kQuadrilinear, d.tile_grid().tile_size());
}

std::size_t tile_bytes(const Dataset& d, const Footprint& f) {
  std::size_t bytes = 0;
  for (const TileId& t : f.tiles()) {
    const TileRect r = d.tile_grid().rect(t.tile);
    bytes += static_cast<std::size_t>(r.width) * r.height * 3;
  }
  return bytes;
}

Image render_tiles(const TiledLightFieldView& view, const Viewer& v, const Dataset& d) {
  Image out;
  render(view, v, {Scheme::kQuadrilinear, d.spec().background, 1}, out);
  return out;
}

Image render_whole(const LightFieldView& view, const Viewer& v, const Dataset& d) {
  Image out;
  render(view, v, {Scheme::kQuadrilinear, d.spec().background, 1}, out);
  return out;
}

TEST_CASE("two loops share one decoded tile: decoded once, by the first loop that needs it") {
  Datasets data;
  const Dataset& d = data.tiled();
  TileStore store(data.catalog, 1 << 20, 2);
  ImageCache first(store, 0), second(store, 1);
  JpegCodec codec0, codec1;
  const Viewer v = viewer_at(d.geometry(), 3);
  const Footprint f = footprint_of(d, v);
  REQUIRE(f.tile_count() > 0);

  const TiledLightFieldView a = first.view(0, d, f, codec0);  // a copy: the pointers
  CHECK(first.misses() == static_cast<std::uint64_t>(f.tile_count()));
  CHECK(first.hits() == 0);
  const TiledLightFieldView& b = second.view(0, d, f, codec1);
  CHECK(second.misses() == 0);
  CHECK(second.hits() == static_cast<std::uint64_t>(f.tile_count()));
  for (const TileId& t : f.tiles()) {
    const std::size_t i = static_cast<std::size_t>(t.camera) * d.tile_grid().count() + t.tile;
    CHECK(a.tiles[i] != nullptr);
    CHECK(a.tiles[i] == b.tiles[i]);  // the same bytes, not a second copy
  }
  // One copy's bytes, whatever the number of loops.
  CHECK(store.bytes() == tile_bytes(d, f));
  // And the frame is the whole light field's.
  const DecodedLightField all = decode_all(d, 1);
  CHECK(render_tiles(b, v, d).pixels == render_whole(all.view(), v, d).pixels);
  first.end_job();
  second.end_job();
}

TEST_CASE("decoded bytes stay within the capacity across loops, but for a frame larger alone") {
  Datasets data;
  const Dataset& d = data.tiled();
  const DecodedLightField all = decode_all(d, 1);

  SUBCASE("every frame's footprint fits: never above the capacity") {
    // Under half the light field (a frame's footprint takes a third of it): frames keep evicting
    // each other's tiles.
    const std::size_t capacity = data.decoded_bytes() * 9 / 20;
    TileStore store(data.catalog, capacity, 2);
    ImageCache loops[2] = {ImageCache(store, 0), ImageCache(store, 1)};
    JpegCodec codec;
    for (int i = 0; i < 96; ++i) {
      const Viewer v = viewer_at(d.geometry(), i);
      const Footprint f = footprint_of(d, v);
      REQUIRE(tile_bytes(d, f) <= capacity);
      ImageCache& loop = loops[i % 2];
      const TiledLightFieldView& view = loop.view(0, d, f, codec);
      CHECK(store.bytes() <= capacity);
      if (i % 8 == 0)
        CHECK(render_tiles(view, v, d).pixels == render_whole(all.view(), v, d).pixels);
      loop.end_job();
    }
    CHECK(store.evictions() > 0);
    CHECK(store.peak_bytes() <= capacity);
    CHECK(loops[0].misses() + loops[1].misses() > 0);
  }

  SUBCASE("a frame whose footprint alone is larger: exceeded by that frame's tiles only") {
    const Viewer v = viewer_at(d.geometry(), 0, 48);
    const Footprint f = footprint_of(d, v);
    const std::size_t capacity = tile_bytes(d, f) / 2;
    TileStore store(data.catalog, capacity, 2);
    ImageCache loop(store, 0);
    JpegCodec codec;
    const TiledLightFieldView& view = loop.view(0, d, f, codec);
    CHECK(store.bytes() == tile_bytes(d, f));  // all of the frame, nothing else
    CHECK(render_tiles(view, v, d).pixels == render_whole(all.view(), v, d).pixels);
    loop.end_job();
    // The next frame makes room from the last one's tiles, no longer in use.
    Footprint small(d.geometry().camera_count(), d.tile_grid());
    small.add(0, 0);
    small.add(7, 5);
    loop.view(0, d, small, codec);
    CHECK(store.bytes() <= capacity);
    loop.end_job();
  }

  SUBCASE("a whole light field counts, and is built only within half the capacity") {
    TileStore too_small(data.catalog, 2 * data.decoded_bytes() - 1, 1);
    CHECK_FALSE(too_small.may_hold_whole(0));
    TileStore store(data.catalog, 2 * data.decoded_bytes(), 2);
    ImageCache loop(store, 0);
    JpegCodec codec;
    REQUIRE(store.may_hold_whole(0));
    REQUIRE(loop.claim_whole(0));
    CHECK_FALSE(ImageCache(store, 1).claim_whole(0));  // one loop builds it
    while (!loop.build_more(0, codec, 16)) {
      CHECK(store.bytes() <= store.capacity());
      loop.end_job();
    }
    loop.end_job();
    REQUIRE(loop.complete(0, d));
    // Every tile decoded once; the tiles gone once the whole holds them.
    CHECK(loop.misses() ==
          static_cast<std::uint64_t>(d.geometry().camera_count()) * d.tile_grid().count());
    CHECK(store.bytes() == data.decoded_bytes());
    const Viewer v = viewer_at(d.geometry(), 7);
    CHECK(render_whole(loop.whole(0, d), v, d).pixels == render_whole(all.view(), v, d).pixels);
  }
}

TEST_CASE("eviction while two loops render is safe: every frame has the light field's pixels") {
  Datasets data;
  const Dataset& d = data.tiled();
  const DecodedLightField all = decode_all(d, 1);
  constexpr int kViews = 48;
  std::vector<Image> expected;
  for (int i = 0; i < kViews; ++i)
    expected.push_back(render_whole(all.view(), viewer_at(d.geometry(), i, 16), d));

  const auto run = [&](std::size_t capacity, bool build_whole) {
    TileStore store(data.catalog, capacity, 2);
    std::atomic<int> wrong{0};
    const auto loop = [&](int index) {
      ImageCache cache(store, index);
      JpegCodec codec;
      bool building = build_whole && cache.claim_whole(0);
      for (int n = 0; n < 150; ++n) {
        const int i = (n * 7 + index * 13) % kViews;
        const Viewer v = viewer_at(d.geometry(), i, 16);
        Image frame;
        if (cache.complete(0, d)) {
          frame = render_whole(cache.whole(0, d), v, d);
        } else {
          frame = render_tiles(cache.view(0, d, footprint_of(d, v), codec), v, d);
        }
        if (frame.pixels != expected[static_cast<std::size_t>(i)].pixels) ++wrong;
        cache.end_job();
        if (building) {
          building = !cache.build_more(0, codec, 16);
          cache.end_job();
        }
      }
    };
    std::thread other(loop, 1);
    loop(0);
    other.join();
    CHECK(wrong.load() == 0);
    return store.evictions();
  };
  SUBCASE("a store of a fifth of the light field, frames of a third of it") {
    // Evictions depend on how the two loops' frames overlap in time (a frame in progress protects
    // the tiles of the frames since it began), so they are reported, not required; the next
    // subcase requires them.
    MESSAGE(run(data.decoded_bytes() / 5, false) << " tiles evicted");
  }
  SUBCASE("a whole built by one loop while the other renders from tiles") {
    run(4 * data.decoded_bytes(), true);
  }
  SUBCASE("small frames, a small store: tiles evicted all the time") {
    // Each frame eight tiles of its own choosing; every tile's bytes compared with the light
    // field's (a tile freed while read would differ, and ThreadSanitizer reports it).
    TileStore store(data.catalog, data.decoded_bytes() / 8, 2);
    const TileGrid& grid = d.tile_grid();
    std::atomic<int> wrong{0};
    const auto loop = [&](int index) {
      ImageCache cache(store, index);
      JpegCodec codec;
      for (int n = 0; n < 400; ++n) {
        Footprint f(d.geometry().camera_count(), grid);
        for (int k = 0; k < 8; ++k) {
          const int camera = (n * 5 + k * 3 + index * 7) % d.geometry().camera_count();
          f.add(camera, (n + k * 5 + index) % grid.count());
        }
        const TiledLightFieldView& view = cache.view(0, d, f, codec);
        for (const TileId& t : f.tiles()) {
          const std::uint8_t* pixels =
              view.tiles[static_cast<std::size_t>(t.camera) * grid.count() + t.tile];
          const TileRect r = grid.rect(t.tile);
          const Image& image = all.images[static_cast<std::size_t>(t.camera)];
          for (int y = 0; y < r.height; ++y) {
            const std::uint8_t* row = image.row(r.y + y) + 3 * r.x;
            if (!std::equal(row, row + 3 * r.width,
                            pixels + static_cast<std::size_t>(3 * r.width * y)))
              ++wrong;
          }
        }
        cache.end_job();
      }
    };
    std::thread other(loop, 1);
    loop(0);
    other.join();
    CHECK(wrong.load() == 0);
    CHECK(store.evictions() > 0);
    // While the loops' frames overlapped, each kept the tiles used since the other's frame in
    // progress began (the documented excess); once they are over, a frame brings it back within.
    MESSAGE("peak " << store.peak_bytes() << " bytes, capacity " << store.capacity());
    for (int index = 0; index < 2; ++index) {
      ImageCache cache(store, index);
      JpegCodec codec;
      Footprint f(d.geometry().camera_count(), grid);
      f.add(index, 0);
      cache.view(0, d, f, codec);
      cache.end_job();
    }
    CHECK(store.bytes() <= store.capacity());
  }
}

TEST_CASE("a cache larger than the light field keeps it: no cliff, hits after warm-up") {
  Datasets data;
  // 1.5 times the decoded light field, on two loops: too little to hold it whole (half), so
  // frames take their footprints' tiles, all of which fit. Before the tiles were shared, each
  // loop had half of this and evicted whole images a frame later needed again.
  testing::ServerProcess server(data.dir.path(),
                                {"--dataset", (data.dir / "tiled").string(), "--threads", "2",
                                 "--cache-bytes", std::to_string(data.decoded_bytes() * 3 / 2)});
  // Two connections: one on each loop (connections go to the loops in turn).
  testing::Connection a(server.port()), b(server.port());
  a.hello();
  b.hello();
  const SlabGeometry& g = data.tiled().geometry();
  const auto frames = [&](int from, int to) {
    for (int i = from; i < to; ++i) {
      testing::Connection& c = i % 2 == 0 ? a : b;
      c.send(static_cast<std::uint32_t>(i + 1),
             convert::render_request("tiled", viewer_at(g, i, 32), Scheme::kQuadrilinear,
                                     {.encoding = proto::ImageEncoding::kRaw}));
      const auto reply = c.receive();
      REQUIRE(reply);
      as<proto::Frame>(*reply);
    }
  };
  const auto stats = [&] {
    a.send(0, proto::GetStats{});
    const auto reply = a.receive();
    REQUIRE(reply);
    return as<proto::Stats>(*reply);
  };
  frames(0, 96);  // every viewpoint on both loops
  const proto::Stats warm = stats();
  frames(96, 288);
  const proto::Stats after = stats();
  const double hits = static_cast<double>(after.cache_hits - warm.cache_hits);
  const double misses = static_cast<double>(after.cache_misses - warm.cache_misses);
  MESSAGE("hit rate after warm-up " << hits / (hits + misses) << " (" << hits << " hits, " << misses
                                    << " misses)");
  REQUIRE(hits + misses > 0);
  CHECK(hits / (hits + misses) > 0.95);
}

}  // namespace
}  // namespace lf
