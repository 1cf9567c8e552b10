// lfserver end to end over loopback: every message type, pipelining, a whole dataset stream
// checked against the manifest's checksums, remote frames identical to local renders, many
// connections, configuration, graceful shutdown.
#include <csignal>
#include <map>
#include <set>
#include <thread>

#include "codec/jpeg.h"
#include "common/crc32.h"
#include "common/file_io.h"
#include "common/image_metrics.h"
#include "convert/convert.h"
#include "dataset/dataset.h"
#include "dataset/decoded.h"
#include "render/footprint.h"
#include "render/render.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace fs = std::filesystem;
namespace proto = protocol;
using testing::as;

struct Fixture {
  testing::TempDir dir;
  std::unique_ptr<testing::ServerProcess> server;
  explicit Fixture(std::vector<std::string> extra = {}) {
    testing::write_test_datasets(dir.path());
    std::vector<std::string> args = {"--dataset", (dir / "tiled").string(), "--dataset",
                                     (dir / "raw").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    server = std::make_unique<testing::ServerProcess>(dir.path(), args);
  }
};

proto::Render render_request(const std::string& dataset, const Dataset& d, Vec3 eye, int size,
                             Scheme scheme, proto::ImageEncoding encoding) {
  return convert::render_request(
      dataset, default_viewer(d.geometry(), eye, size, size), scheme,
      {.encoding = encoding, .jpeg_quality = 95, .subsampling = proto::Subsampling::k444});
}

Image local_render(const Dataset& d, const proto::Render& r) {
  const DecodedLightField lf = decode_all(d, 1);
  Image out;
  render(lf.view(), convert::viewer_of(r), {convert::scheme_of(r), d.spec().background, 1}, out);
  return out;
}

const proto::ErrorReply& as_error(const testing::Reply& r) {
  return as<proto::ErrorReply>(r);
}

TEST_CASE("depth-corrected frames: the local renderer's pixels, or an error that says why not") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::write_depth_dataset(dir / "depth");
  const std::vector<std::string> datasets = {"--dataset", (dir / "depth").string(), "--dataset",
                                             (dir / "tiled").string()};
  const Dataset d = Dataset::open(dir / "depth");
  const proto::Render req = render_request("depth", d, {0.3, -0.2, 9}, 40, Scheme::kDepthCorrected,
                                           proto::ImageEncoding::kRaw);
  {
    testing::ServerProcess server(dir.path(), datasets);
    testing::Connection c(server.port());
    c.hello();
    // Until the whole light field (with its disparity maps) is decoded: BUSY, retry soon.
    std::optional<testing::Reply> r;
    for (int attempt = 0; attempt < 200; ++attempt) {
      c.send(50, req);
      r = c.receive();
      REQUIRE(r);
      if (!std::holds_alternative<proto::ErrorReply>(r->message)) break;
      const auto& error = as<proto::ErrorReply>(*r);
      REQUIRE(error.code == proto::ErrorCode::kBusy);
      CHECK(error.message.find("still being decoded whole") != std::string::npos);
      CHECK(error.retry_after_s > 0);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const auto& frame = as<proto::Frame>(*r);
    const Image local = local_render(d, req);
    CHECK(
        std::equal(frame.data.begin(), frame.data.end(), local.pixels.begin(), local.pixels.end()));
    // A dataset without depth maps.
    c.send(51, render_request("tiled", Dataset::open(dir / "tiled"), {0.3, -0.2, 9}, 40,
                              Scheme::kDepthCorrected, proto::ImageEncoding::kRaw));
    r = c.receive();
    REQUIRE(r);
    CHECK(as<proto::ErrorReply>(*r).code == proto::ErrorCode::kOutOfRange);
    CHECK(as<proto::ErrorReply>(*r).message ==
          "dataset tiled has no depth maps, which the depth-corrected scheme needs");
  }
  // A cache too small to hold it whole; one that holds its images whole (115,200 bytes, under
  // half of 300,000) but not its disparity maps beside them (153,600 more).
  for (const char* cache : {"65536", "300000"}) {
    CAPTURE(cache);
    std::vector<std::string> small = datasets;
    small.insert(small.end(), {"--cache-bytes", cache});
    testing::ServerProcess server(dir.path(), small);
    testing::Connection c(server.port());
    c.hello();
    std::optional<testing::Reply> r;
    for (int attempt = 0; attempt < 200; ++attempt) {
      c.send(52, req);
      r = c.receive();
      REQUIRE(r);
      if (as_error(*r).code != proto::ErrorCode::kBusy) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    CHECK(as_error(*r).code == proto::ErrorCode::kOutOfRange);
    CHECK(as_error(*r).message.find(std::string(cache) == "65536"
                                        ? "does not fit whole"
                                        : "depth maps of dataset depth do not fit beside") !=
          std::string::npos);
  }
}

TEST_CASE("depth maps served: METADATA's range, GET_IMAGE's depth layer as stored") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  testing::write_depth_dataset(dir / "depth");
  const Dataset d = Dataset::open(dir / "depth");
  testing::ServerProcess server(
      dir.path(), {"--dataset", (dir / "depth").string(), "--dataset", (dir / "tiled").string()});
  testing::Connection c(server.port());
  c.hello();

  c.send(1, proto::GetMetadata{"depth"});
  auto r = c.receive();
  REQUIRE(r);
  const auto& m = as<proto::Metadata>(*r);
  CHECK(m.depth_maps == 1);
  CHECK(m.depth_disparity_low == d.depth_disparity_range().low);
  CHECK(m.depth_disparity_high == d.depth_disparity_range().high);
  CHECK(m.depth_disparity_low < m.depth_disparity_high);
  c.send(2, proto::GetMetadata{"tiled"});
  r = c.receive();
  REQUIRE(r);
  CHECK(as<proto::Metadata>(*r).depth_maps == 0);

  // One stored tile: the bytes of depth.pack, which decode to the camera's map.
  proto::GetImage tile{
      "depth", 3, 2, {16, 16, 16, 16}, proto::WantedEncoding::kStored, proto::ImageLayer::kDepth};
  c.send(3, tile);
  r = c.receive();
  REQUIRE(r);
  const int camera = d.geometry().camera_index(3, 2);
  const int t = d.tile_grid().tile_at(16, 16);
  const auto& image = as<proto::ImageData>(*r);
  CHECK(image.encoding == proto::ImageEncoding::kDepthDeflate);
  CHECK(image.crc32 == crc32(image.data));
  CHECK(image.crc32 == d.depth_tile_crc(camera, t));
  const auto stored = d.depth_tile_bytes(camera, t);
  CHECK(std::equal(image.data.begin(), image.data.end(), stored.begin(), stored.end()));

  // A whole map: every tile, in tile order.
  c.send(4, proto::GetImage{
                "depth", 3, 2, {}, proto::WantedEncoding::kStored, proto::ImageLayer::kDepth});
  for (int i = 0; i < d.tile_grid().count(); ++i) {
    r = c.receive();
    REQUIRE(r);
    CHECK(r->header.request_id == 4);
    const auto& part = as<proto::ImageData>(*r);
    CHECK(convert::wire_rect(d.tile_grid().rect(i)) == part.rect);
    CHECK(part.crc32 == d.depth_tile_crc(camera, i));
  }

  // Refusals, each saying why: a cut, another encoding, a dataset without depth maps.
  const auto refused = [&](std::uint32_t id, const proto::GetImage& request) {
    c.send(id, request);
    auto reply = c.receive();
    REQUIRE(reply);
    CHECK(as_error(*reply).code == proto::ErrorCode::kOutOfRange);
    return as_error(*reply).message;
  };
  CHECK(refused(5, {"depth",
                    3,
                    2,
                    {16, 16, 8, 8},
                    proto::WantedEncoding::kStored,
                    proto::ImageLayer::kDepth})
            .find("in their stored tiles only (16 px") != std::string::npos);
  CHECK(refused(6, {"depth", 3, 2, {}, proto::WantedEncoding::kRaw, proto::ImageLayer::kDepth})
            .find("depth tiles are sent as stored only") != std::string::npos);
  CHECK(refused(7, {"tiled", 0, 0, {}, proto::WantedEncoding::kStored, proto::ImageLayer::kDepth})
            .find("dataset tiled has no depth maps") != std::string::npos);
  // The connection is still good.
  c.send(8, tile);
  r = c.receive();
  REQUIRE(r);
  CHECK(as<proto::ImageData>(*r).crc32 == d.depth_tile_crc(camera, t));
}

TEST_CASE("hello, datasets, metadata, ping, stats and bye") {
  Fixture f;
  testing::Connection c(f.server->port());
  const proto::Welcome w = c.hello();
  CHECK(w.version == 1);
  CHECK(w.max_in_flight == 64);
  CHECK(w.server_name == "lfserver");

  c.send(2, proto::ListDatasets{});
  auto r = c.receive();
  REQUIRE(r);
  CHECK(r->header.request_id == 2);
  const auto& list = as<proto::DatasetList>(*r);
  REQUIRE(list.datasets.size() == 2);
  CHECK(list.datasets[0].name == "tiled");
  CHECK(list.datasets[0].tile_size == 16);
  CHECK(list.datasets[1].name == "raw");
  CHECK(list.datasets[1].encoding == proto::ImageEncoding::kRaw);

  c.send(3, proto::GetMetadata{"tiled"});
  r = c.receive();
  REQUIRE(r);
  const auto& m = as<proto::Metadata>(*r);
  const Dataset tiled = Dataset::open(f.dir / "tiled");
  CHECK(m.cameras_u == 5);
  CHECK(m.cameras_v == 4);
  CHECK(m.camera_spacing_u == tiled.geometry().camera_spacing_u);
  CHECK(m.focal_distance == 4);
  CHECK(m.image_width == 64);
  CHECK(m.pixel_pitch_t == tiled.geometry().pixel_pitch_t);
  CHECK(m.encoding == proto::ImageEncoding::kJpeg);
  CHECK(m.jpeg_quality == 95);
  CHECK(m.subsampling == proto::Subsampling::k444);
  CHECK(m.background == std::array<std::uint8_t, 3>{9, 8, 7});
  std::uint64_t stored = 0;
  for (int cam = 0; cam < 20; ++cam) stored += tiled.image_stored_bytes(cam);
  CHECK(m.stored_bytes == stored);

  c.send(4, proto::Ping{77});
  r = c.receive();
  REQUIRE(r);
  CHECK(as<proto::Pong>(*r).payload == 77);

  c.send(5, proto::GetStats{});
  r = c.receive();
  REQUIRE(r);
  const auto& s = as<proto::Stats>(*r);
  CHECK(s.connections_open == 1);
  CHECK(s.requests >= 4);
  CHECK(s.loops >= 1);

  c.send(6, proto::Bye{});
  r = c.receive();
  REQUIRE(r);
  as<proto::Bye>(*r);
  CHECK(c.closed_by_server());
  CHECK(f.server->stop() == 0);
}

TEST_CASE("images and tiles as stored, cut and transcoded") {
  Fixture f;
  const Dataset tiled = Dataset::open(f.dir / "tiled");
  const Dataset raw = Dataset::open(f.dir / "raw");
  testing::Connection c(f.server->port());
  c.hello();
  JpegCodec codec;

  // A whole image of a tiled dataset: every stored tile, as stored, with its checksum.
  c.send(10, proto::GetImage{"tiled", 2, 3, {}, proto::WantedEncoding::kStored});
  const int camera = tiled.geometry().camera_index(2, 3);
  std::set<int> tiles;
  for (int i = 0; i < tiled.tile_grid().count(); ++i) {
    auto r = c.receive();
    REQUIRE(r);
    CHECK(r->header.request_id == 10);
    const auto& image = as<proto::ImageData>(*r);
    CHECK(image.camera_j == 2);
    CHECK(image.camera_k == 3);
    CHECK(image.encoding == proto::ImageEncoding::kJpeg);
    const int tile = tiled.tile_grid().tile_at(image.rect.x, image.rect.y);
    tiles.insert(tile);
    const auto stored = tiled.tile_bytes(camera, tile);
    CHECK(std::equal(image.data.begin(), image.data.end(), stored.begin(), stored.end()));
    CHECK(image.crc32 == crc32(image.data));
  }
  CHECK(tiles.size() == static_cast<std::size_t>(tiled.tile_grid().count()));

  // One stored tile by its rectangle.
  c.send(11, proto::GetImage{"tiled", 0, 0, {16, 32, 16, 16}, proto::WantedEncoding::kStored});
  auto r = c.receive();
  REQUIRE(r);
  const auto& tile = as<proto::ImageData>(*r);
  CHECK(tile.rect == proto::PixelRect{16, 32, 16, 16});
  const auto stored = tiled.tile_bytes(0, tiled.tile_grid().tile_at(16, 32));
  CHECK(std::equal(tile.data.begin(), tile.data.end(), stored.begin(), stored.end()));

  // A rectangle that is not a stored tile, as raw: the decoded pixels of that region.
  c.send(12, proto::GetImage{"tiled", 4, 1, {5, 7, 30, 20}, proto::WantedEncoding::kRaw});
  r = c.receive();
  REQUIRE(r);
  const auto& cut = as<proto::ImageData>(*r);
  CHECK(cut.rect == proto::PixelRect{5, 7, 30, 20});
  CHECK(cut.encoding == proto::ImageEncoding::kRaw);
  Image whole;
  tiled.decode_image(tiled.geometry().camera_index(4, 1), whole, codec);
  const Image expected = crop(whole, 5, 7, 30, 20);
  CHECK(
      std::equal(cut.data.begin(), cut.data.end(), expected.pixels.begin(), expected.pixels.end()));
  CHECK(cut.crc32 == crc32(cut.data));

  // A raw image as JPEG.
  c.send(13, proto::GetImage{"raw", 3, 2, {}, proto::WantedEncoding::kJpeg});
  r = c.receive();
  REQUIRE(r);
  const auto& jpeg = as<proto::ImageData>(*r);
  CHECK(jpeg.encoding == proto::ImageEncoding::kJpeg);
  Image decoded;
  codec.decode(jpeg.data, decoded);
  CHECK(decoded.width == 40);
  CHECK(decoded.height == 30);

  // A raw whole image, as stored: the mapping's bytes.
  c.send(14, proto::GetImage{"raw", 1, 1, {}, proto::WantedEncoding::kStored});
  r = c.receive();
  REQUIRE(r);
  const auto& plain = as<proto::ImageData>(*r);
  Image original;
  raw.decode_image(raw.geometry().camera_index(1, 1), original, codec);
  CHECK(std::equal(plain.data.begin(), plain.data.end(), original.pixels.begin(),
                   original.pixels.end()));
}

TEST_CASE("a whole dataset stream matches the manifest's checksums") {
  Fixture f;
  const Dataset tiled = Dataset::open(f.dir / "tiled");
  const auto manifest = nlohmann::json::parse(read_text_file(f.dir / "tiled" / kManifestFile));
  testing::Connection c(f.server->port());
  c.hello();
  c.send(20, proto::GetDataset{"tiled", proto::WantedEncoding::kStored});
  // Per image: its tiles' CRCs in tile order, combined as the manifest defines.
  std::map<int, std::map<int, std::pair<std::uint32_t, std::size_t>>> parts;
  std::uint64_t bytes = 0;
  while (true) {
    auto r = c.receive();
    REQUIRE(r);
    CHECK(r->header.request_id == 20);
    if (std::holds_alternative<proto::DatasetEnd>(r->message)) {
      const auto& end = as<proto::DatasetEnd>(*r);
      CHECK(end.images == 20);
      CHECK(end.parts == 20u * 12u);
      CHECK(end.bytes == bytes);
      break;
    }
    const auto& image = as<proto::ImageData>(*r);
    REQUIRE(crc32(image.data) == image.crc32);
    const int camera = tiled.geometry().camera_index(image.camera_j, image.camera_k);
    parts[camera][tiled.tile_grid().tile_at(image.rect.x, image.rect.y)] = {image.crc32,
                                                                            image.data.size()};
    bytes += image.data.size();
  }
  REQUIRE(parts.size() == 20);
  for (const auto& entry : manifest["images"]) {
    const int camera = tiled.geometry().camera_index(entry["camera"][0], entry["camera"][1]);
    const auto& tiles = parts[camera];
    REQUIRE(tiles.size() == 12);
    std::uint32_t crc = 0;
    for (const auto& [tile, part] : tiles)
      crc = tile == 0 ? part.first : crc32_combine(crc, part.first, part.second);
    char hex[9];
    std::snprintf(hex, sizeof hex, "%08x", crc);
    CHECK(entry["crc32"] == std::string(hex));
  }

  // The same dataset decoded to raw by the server: whole images.
  c.send(21, proto::GetDataset{"tiled", proto::WantedEncoding::kRaw});
  int images = 0;
  JpegCodec codec;
  while (true) {
    auto r = c.receive();
    REQUIRE(r);
    if (std::holds_alternative<proto::DatasetEnd>(r->message)) break;
    const auto& image = as<proto::ImageData>(*r);
    CHECK(image.encoding == proto::ImageEncoding::kRaw);
    CHECK(image.rect == proto::PixelRect{0, 0, 64, 48});
    Image expected;
    tiled.decode_image(tiled.geometry().camera_index(image.camera_j, image.camera_k), expected,
                       codec);
    CHECK(std::equal(image.data.begin(), image.data.end(), expected.pixels.begin(),
                     expected.pixels.end()));
    ++images;
  }
  CHECK(images == 20);
}

TEST_CASE("a light field the cache holds whole is decoded between requests after its first frame") {
  Fixture f({"--threads", "1"});
  testing::Connection c(f.server->port());
  c.hello();
  const Dataset d = Dataset::open(f.dir / "tiled");
  const std::uint64_t all =
      static_cast<std::uint64_t>(d.geometry().camera_count()) * d.tile_grid().count();
  const auto decoded = [&](std::uint32_t id) {
    c.send(id, proto::GetStats{});
    auto r = c.receive();
    REQUIRE(r);
    return as<proto::Stats>(*r).cache_misses;
  };
  const auto check_frame = [&](const proto::Render& req, const testing::Reply& r) {
    const Image local = local_render(d, req);
    const auto& data = as<proto::Frame>(r).data;
    CHECK(std::equal(data.begin(), data.end(), local.pixels.begin(), local.pixels.end()));
  };
  const auto render_and_check = [&](std::uint32_t id, Vec3 eye) {
    const proto::Render req =
        render_request("tiled", d, eye, 24, Scheme::kUVBilinear, proto::ImageEncoding::kRaw);
    c.send(id, req);
    auto r = c.receive();
    REQUIRE(r);
    check_frame(req, *r);
  };
  // The first frame decodes exactly its footprint (a close view needs a few of the tiles), not
  // everything. The background decodes only while no job is queued, so the count is read while
  // renders of the raw dataset (which decode nothing) still wait in the loop's queue: all sent
  // in one burst behind the first frame, the stats request sent as soon as that frame is back.
  const Scheme scheme = Scheme::kUVBilinear;
  const proto::Render first_req =
      render_request("tiled", d, {0.2, -0.1, 3}, 24, scheme, proto::ImageEncoding::kRaw);
  const Footprint footprint = compute_footprint(d.geometry(), convert::viewer_of(first_req), scheme,
                                                d.tile_grid().tile_size());
  const Dataset raw = Dataset::open(f.dir / "raw");
  const proto::Render busy = render_request("raw", raw, {0.1, 0.1, 6}, 512, Scheme::kQuadrilinear,
                                            proto::ImageEncoding::kJpeg);
  constexpr std::uint32_t kBusy = 20;
  std::vector<std::uint8_t> burst = proto::encode_frame(1, first_req);
  for (std::uint32_t i = 0; i < kBusy; ++i) proto::append_frame(burst, 100 + i, busy);
  c.send_bytes(burst);
  auto r = c.receive();
  REQUIRE(r);
  REQUIRE(r->header.request_id == 1);
  c.send(2, proto::GetStats{});
  std::optional<std::uint64_t> first;
  std::uint32_t busy_before_stats = 0;
  for (std::uint32_t n = 0; n <= kBusy; ++n) {
    auto reply = c.receive();
    REQUIRE(reply);
    if (reply->header.request_id == 2) {
      first = as<proto::Stats>(*reply).cache_misses;
    } else if (!first) {
      ++busy_before_stats;
    }
  }
  REQUIRE(first);
  REQUIRE_MESSAGE(busy_before_stats < kBusy,
                  "every queued render finished before the stats were read");
  const auto needed = static_cast<std::uint64_t>(footprint.tile_count());
  CHECK(*first == needed);
  CHECK(needed < all);
  check_frame(first_req, *r);
  // The rest follows while the connection is idle.
  std::uint64_t now = *first;
  const auto complete = [&] { return (now = decoded(3)) == all; };
  REQUIRE_MESSAGE(testing::wait_until(complete, std::chrono::seconds(30)),
                  now << " of " << all << " tiles decoded");
  // From then on frames decode nothing, from any viewpoint.
  render_and_check(4, {-0.4, 0.3, 7});
  render_and_check(5, {0.1, 0.1, 20});
  CHECK(decoded(6) == all);
}

TEST_CASE("remote frames are the local renderer's pixels, with the server's timings") {
  // With the default cache the small light fields are decoded whole and rendered without a
  // footprint; with a small one each frame decodes its footprint's tiles.
  for (const char* cache : {"536870912", "65536"}) {
    Fixture small({"--cache-bytes", cache});
    testing::Connection sc(small.server->port());
    sc.hello();
    for (int repeat = 0; repeat < 2; ++repeat) {
      const Dataset d = Dataset::open(small.dir / "tiled");
      CAPTURE(cache);
      const proto::Render req = render_request("tiled", d, {0.3 - 0.4 * repeat, -0.2, 9}, 40,
                                               Scheme::kQuadrilinear, proto::ImageEncoding::kRaw);
      sc.send(40, req);
      auto r = sc.receive();
      REQUIRE(r);
      const auto& frame = as<proto::Frame>(*r);
      const Image local = local_render(d, req);
      CHECK(std::equal(frame.data.begin(), frame.data.end(), local.pixels.begin(),
                       local.pixels.end()));
    }
  }
  Fixture f;
  testing::Connection c(f.server->port());
  c.hello();
  for (const char* name : {"tiled", "raw"}) {
    const Dataset d = Dataset::open(f.dir / name);
    for (const Scheme scheme : kPlaneSchemes) {
      CAPTURE(name);
      CAPTURE(to_string(scheme));
      const proto::Render req =
          render_request(name, d, {0.3, -0.2, 9}, 48, scheme, proto::ImageEncoding::kRaw);
      const auto sent = std::chrono::steady_clock::now();
      c.send(30, req, 1 /* checksum */);
      auto r = c.receive();
      const auto round_trip = std::chrono::steady_clock::now() - sent;
      REQUIRE(r);
      const auto& frame = as<proto::Frame>(*r);
      CHECK(frame.width == 48);
      CHECK(frame.crc32 == crc32(frame.data));
      // The server's timings: the render took time, and all of them (from the request's arrival
      // to the encoded frame) lie within the round trip the client saw.
      CHECK(frame.render_us > 0);
      const std::uint64_t server_us =
          std::uint64_t{frame.queued_us} + frame.cache_us + frame.render_us + frame.encode_us;
      const auto round_trip_us = std::chrono::duration_cast<std::chrono::microseconds>(round_trip);
      CHECK(server_us <= static_cast<std::uint64_t>(round_trip_us.count()));
      const Image local = local_render(d, req);
      CHECK(std::equal(frame.data.begin(), frame.data.end(), local.pixels.begin(),
                       local.pixels.end()));
    }
  }
  // JPEG frames decode to nearly the same picture.
  const Dataset d = Dataset::open(f.dir / "tiled");
  const proto::Render req = render_request("tiled", d, {0.1, 0.1, 12}, 64, Scheme::kUVBilinear,
                                           proto::ImageEncoding::kJpeg);
  c.send(31, req);
  auto r = c.receive();
  REQUIRE(r);
  const auto& frame = as<proto::Frame>(*r);
  CHECK(frame.encoding == proto::ImageEncoding::kJpeg);
  CHECK(frame.crc32 == 0);  // not asked for
  Image decoded;
  JpegCodec codec;
  codec.decode(frame.data, decoded);
  CHECK(compare_images(decoded, local_render(d, req)).psnr_db > 30);
}

TEST_CASE("RENDER's JPEG frames are the local render's JPEG, odd sizes, both DCTs") {
  // The server renders JPEG frames as YCbCr planes and compresses those (render.h); the planes are
  // libjpeg's conversion of the RGB frame exactly, so the frame is the JPEG of the local render,
  // with either DCT, byte for byte where TurboJPEG's two interfaces pad alike.
  for (const JpegDct dct : {JpegDct::kAccurate, JpegDct::kFast}) {
    Fixture f({"--jpeg-dct", to_string(dct)});
    testing::Connection c(f.server->port());
    c.hello();
    JpegCodec codec;
    std::uint32_t id = 1;
    for (const char* name : {"tiled", "raw"}) {
      const Dataset d = Dataset::open(f.dir / name);
      for (const auto& size : {std::pair{61, 47}, std::pair{64, 64}, std::pair{17, 33}}) {
        for (const proto::Subsampling subsampling :
             {proto::Subsampling::k420, proto::Subsampling::k444}) {
          CAPTURE(to_string(dct));
          CAPTURE(name);
          CAPTURE(size.first);
          CAPTURE(size.second);
          const proto::Render req = convert::render_request(
              name, default_viewer(d.geometry(), {0.2, -0.1, 9}, size.first, size.second),
              Scheme::kQuadrilinear,
              {.encoding = proto::ImageEncoding::kJpeg,
               .jpeg_quality = 90,
               .subsampling = subsampling});
          c.send(id, req);
          auto r = c.receive();
          REQUIRE(r);
          REQUIRE(r->header.request_id == id);
          ++id;
          const auto& frame = as<proto::Frame>(*r);
          CHECK(frame.encoding == proto::ImageEncoding::kJpeg);
          const Image local = local_render(d, req);
          std::vector<std::uint8_t> expected;
          codec.encode_into(local.pixels.data(), local.width, local.height, 90,
                            convert::chroma_subsampling(subsampling), expected, dct);
          Image decoded;
          codec.decode(frame.data, decoded);
          CHECK(decoded.width == size.first);
          CHECK(decoded.height == size.second);
          // As close to the local render as the RGB path's JPEG of it (the test datasets' fine
          // detail costs 4:2:0 at q90 down to 20 dB).
          CHECK(compare_images(decoded, local).psnr_db >=
                compare_images(decode_jpeg(expected), local).psnr_db - 0.5);
          // Byte for byte where TurboJPEG's YUV interface pads as its RGB path does (tests/codec):
          // 4:4:4 and whole 16 px blocks; elsewhere the edge blocks within 45 dB.
          if (subsampling == proto::Subsampling::k444 ||
              (size.first % 16 == 0 && size.second % 16 == 0)) {
            CHECK(std::vector<std::uint8_t>(frame.data.begin(), frame.data.end()) == expected);
          } else {
            CHECK(compare_images(decoded, decode_jpeg(expected)).psnr_db >= 45);
          }
        }
      }
    }
  }
}

TEST_CASE("pipelined requests come back by request id, out of order") {
  Fixture f;
  const Dataset d = Dataset::open(f.dir / "tiled");
  testing::Connection c(f.server->port());
  c.hello();
  // Renders are queued work; pings are answered at once: the pong overtakes the frames.
  for (std::uint32_t i = 0; i < 10; ++i) {
    c.send(100 + i, render_request("tiled", d, {0.05 * i, 0, 10}, 128, Scheme::kQuadrilinear,
                                   proto::ImageEncoding::kRaw));
  }
  c.send(200, proto::Ping{1});
  std::vector<std::uint32_t> order;
  for (int i = 0; i < 11; ++i) {
    auto r = c.receive();
    REQUIRE(r);
    order.push_back(r->header.request_id);
  }
  const std::set<std::uint32_t> ids(order.begin(), order.end());
  CHECK(ids.size() == 11);
  CHECK(ids.count(200) == 1);
  CHECK(order.back() != 200);  // the pong did not wait for all ten frames
}

TEST_CASE("200 concurrent connections are all served") {
  Fixture f;
  const Dataset d = Dataset::open(f.dir / "raw");
  std::vector<std::unique_ptr<testing::Connection>> connections;
  for (int i = 0; i < 200; ++i)
    connections.push_back(std::make_unique<testing::Connection>(f.server->port()));
  for (auto& c : connections) c->send(1, proto::Hello{1, 1, 0, "many", ""});
  for (std::size_t i = 0; i < connections.size(); ++i) {
    connections[i]->send(2, render_request("raw", d, {0.01 * static_cast<double>(i), 0, 6}, 16,
                                           Scheme::kUVBilinear, proto::ImageEncoding::kRaw));
  }
  int frames = 0;
  for (auto& c : connections) {
    auto w = c->receive();
    REQUIRE(w);
    as<proto::Welcome>(*w);
    auto r = c->receive();
    REQUIRE(r);
    if (std::holds_alternative<proto::Frame>(r->message)) ++frames;
  }
  CHECK(frames == 200);
  testing::Connection probe(f.server->port());
  probe.hello();
  probe.send(3, proto::GetStats{});
  auto s = probe.receive();
  REQUIRE(s);
  CHECK(as<proto::Stats>(*s).connections_open == 201);
  CHECK(as<proto::Stats>(*s).renders >= 200);
}

TEST_CASE("SIGTERM: no new connections, in-flight work finishes, exit 0") {
  Fixture f;
  const Dataset d = Dataset::open(f.dir / "tiled");
  testing::Connection c(f.server->port());
  c.hello();
  for (std::uint32_t i = 0; i < 20; ++i) {
    c.send(i, render_request("tiled", d, {0.02 * i, 0.01, 8}, 256, Scheme::kQuadrilinear,
                             proto::ImageEncoding::kJpeg));
  }
  // The pong tells that the server has read them all (they came in one burst).
  c.send(99, proto::Ping{0});
  int frames = 0;
  while (true) {
    auto r = c.receive();
    REQUIRE(r);
    if (std::holds_alternative<proto::Pong>(r->message)) break;
    ++frames;
  }
  std::thread stopper([&] { CHECK(f.server->stop(SIGTERM) == 0); });
  while (auto r = c.receive(30)) {
    if (std::holds_alternative<proto::Frame>(r->message)) ++frames;
  }
  stopper.join();
  CHECK_MESSAGE(frames == 20, f.server->log());
}

TEST_CASE("access token, connection limit and config file") {
  testing::TempDir dir;
  testing::write_test_datasets(dir.path());
  write_file_atomic(
      dir / "server.ini",
      std::string_view("# test\ndataset = " + (dir / "raw").string() +
                       "\naccess-token = secret\nmax-connections = 2\nthreads = 1\n"));
  testing::ServerProcess server(dir.path(), {"--config", (dir / "server.ini").string()});
  {
    testing::Connection anonymous(server.port());
    anonymous.send(1, proto::Hello{1, 1, 0, "x", ""});
    auto r = anonymous.receive();
    REQUIRE(r);
    CHECK(as<proto::ErrorReply>(*r).code == proto::ErrorCode::kUnauthorized);
    CHECK(anonymous.closed_by_server());
  }
  // The refused connection counts against the limit until the server has let it go: the first
  // of the two allowed connections watches for that.
  testing::Connection a(server.port());
  a.hello("secret");
  std::uint32_t id = 10;
  const auto only_a_open = [&] {
    a.send(++id, proto::GetStats{});
    auto s = a.receive();
    REQUIRE(s);
    return as<proto::Stats>(*s).connections_open == 1;
  };
  REQUIRE_MESSAGE(testing::wait_until(only_a_open, std::chrono::seconds(30)),
                  "the refused connection stayed open");
  testing::Connection b(server.port());
  b.hello("secret");
  testing::Connection third(server.port());
  auto r = third.receive();
  REQUIRE(r);
  CHECK(as<proto::ErrorReply>(*r).code == proto::ErrorCode::kBusy);
  CHECK(third.closed_by_server());
  CHECK(server.stop() == 0);

  // Unknown keys in a config file are errors.
  write_file_atomic(dir / "bad.ini", std::string_view("dataset = x\ncolour = blue\n"));
  const auto result = testing::run_command(testing::program("lfserver") + " --config " +
                                           (dir / "bad.ini").string());
  CHECK(result.exit_code == 2);
  CHECK(result.output.find("colour") != std::string::npos);
  const auto help = testing::run_command(testing::program("lfserver") + " --help");
  CHECK(help.exit_code == 0);
  CHECK(help.output.find("--max-in-flight") != std::string::npos);
}

}  // namespace
}  // namespace lf
