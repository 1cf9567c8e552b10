// A dataset split by camera range over several servers: two real lfservers on loopback, each
// serving one part with the same partition map, answering GET_HOLDERS, the images they hold and
// NOT_HELD for the rest; bad maps refused at start-up; the HTTP tile route on a part.
#include <fmt/format.h>

#include <boost/beast/http.hpp>

#include "common/file_io.h"
#include "common/process.h"
#include "convert/convert.h"
#include "dataset/dataset.h"
#include "server/dataset_routes.h"
#include "server/partition_map.h"
#include "testing/server_harness.h"

namespace lf {
namespace {

namespace fs = std::filesystem;
namespace proto = protocol;
namespace http = boost::beast::http;
using testing::as;

std::string server_at(std::uint16_t port) {
  return "127.0.0.1:" + std::to_string(port);
}

// The "tiled" test dataset (5x4 cameras, 16 px tiles of 64x48 images: 12 a camera) split in two
// whole-row halves, cameras [0, 10) and [10, 20).
struct Split {
  testing::TempDir dir;
  std::unique_ptr<Dataset> whole;
  fs::path parts[2];
  Split() {
    testing::write_test_datasets(dir.path());
    whole = std::make_unique<Dataset>(Dataset::open(dir / "tiled"));
    for (int i = 0; i < 2; ++i) {
      // Each part under the whole's name, in a folder of its own.
      parts[i] = dir / ("part" + std::to_string(i + 1)) / "tiled";
      fs::create_directories(parts[i].parent_path());
      write_dataset_part(*whole, split_range(whole->geometry(), 2, i + 1), parts[i], false);
    }
  }
  fs::path map(const std::string& name, const std::string& text) const {
    write_file_atomic(dir / name, text);
    return dir / name;
  }
};

std::string two_part_map(std::uint16_t a, std::uint16_t b, std::uint16_t c) {
  return R"({"datasets": {"tiled": [{"cameras": [0, 10], "servers": [")" + server_at(a) +
         R"("]}, {"cameras": [10, 20], "servers": [")" + server_at(b) + R"(", ")" + server_at(c) +
         R"("]}]}})";
}

const proto::ErrorReply& error_of(const testing::Reply& r) {
  return as<proto::ErrorReply>(r);
}

TEST_CASE("two servers, one part each: holders, held images, NOT_HELD, part streams, no renders") {
  Split s;
  const std::uint16_t port_a = free_loopback_port(), port_b = free_loopback_port();
  const std::uint16_t port_c = 1;  // a holder of part 2 that is not running: only named
  const fs::path map = s.map("map.json", two_part_map(port_a, port_b, port_c));
  testing::ServerProcess a(s.dir.path(), {"--dataset", s.parts[0].string(), "--partition-map",
                                          map.string(), "--port", std::to_string(port_a)});
  testing::ServerProcess b(s.dir.path(), {"--dataset", s.parts[1].string(), "--partition-map",
                                          map.string(), "--port", std::to_string(port_b)});
  testing::Connection ca(a.port()), cb(b.port());
  CHECK((ca.hello().capabilities & proto::kCapabilityPartitions) != 0);
  cb.hello();

  // HOLDERS: the map's parts on both, here set on the one that answers.
  for (auto [c, held] : {std::pair{&ca, 0}, std::pair{&cb, 1}}) {
    CAPTURE(held);
    c->send(1, proto::GetHolders{"tiled"});
    const auto r = c->receive();
    REQUIRE(r);
    const auto& h = as<proto::Holders>(*r);
    CHECK(h.dataset == "tiled");
    REQUIRE(h.parts.size() == 2);
    CHECK(h.parts[0] == proto::HolderPart{0, 10, held == 0, {server_at(port_a)}});
    CHECK(h.parts[1] ==
          proto::HolderPart{10, 20, held == 1, {server_at(port_b), server_at(port_c)}});
  }
  ca.send(2, proto::GetHolders{"nope"});
  CHECK(error_of(*ca.receive()).code == proto::ErrorCode::kUnknownDataset);

  // A held camera: the whole's stored tiles. Another: NOT_HELD naming its holders, whatever the
  // rect and encoding.
  ca.send(3, proto::GetImage{"tiled", 4, 1, {16, 16, 16, 16}, proto::WantedEncoding::kStored});
  {
    const auto r = ca.receive();
    REQUIRE(r);
    const auto& image = as<proto::ImageData>(*r);
    const int camera = s.whole->geometry().camera_index(4, 1);
    const auto expected = s.whole->tile_bytes(camera, 5);
    CHECK(std::equal(image.data.begin(), image.data.end(), expected.begin(), expected.end()));
    CHECK(image.crc32 == s.whole->tile_crc(camera, 5));
  }
  for (const proto::GetImage& m :
       {proto::GetImage{"tiled", 3, 2, {}, proto::WantedEncoding::kStored},
        proto::GetImage{"tiled", 3, 2, {16, 16, 16, 16}, proto::WantedEncoding::kStored},
        proto::GetImage{"tiled", 3, 2, {1, 2, 3, 4}, proto::WantedEncoding::kRaw},
        proto::GetImage{"tiled", 3, 2, {}, proto::WantedEncoding::kJpeg}}) {
    ca.send(4, m);
    const auto r = ca.receive();
    REQUIRE(r);
    CHECK(error_of(*r).code == proto::ErrorCode::kNotHeld);
    CHECK(error_of(*r).message == "dataset tiled: camera (3, 2) is held by " + server_at(port_b) +
                                      ", " + server_at(port_c));
  }
  cb.send(5, proto::GetImage{"tiled", 0, 0, {}, proto::WantedEncoding::kRaw});
  CHECK(error_of(*cb.receive()).message ==
        "dataset tiled: camera (0, 0) is held by " + server_at(port_a));
  cb.send(6, proto::GetImage{"tiled", 0, 2, {}, proto::WantedEncoding::kRaw});  // camera 10
  CHECK(as<proto::ImageData>(*cb.receive()).rect == proto::PixelRect{0, 0, 64, 48});

  // RENDER needs the whole dataset.
  ca.send(7, convert::render_request("tiled",
                                     default_viewer(s.whole->geometry(), {0.1, 0.1, 6}, 32, 32),
                                     Scheme::kUVBilinear, {}));
  {
    const auto r = ca.receive();
    REQUIRE(r);
    CHECK(error_of(*r).code == proto::ErrorCode::kNotHeld);
    CHECK(error_of(*r).message ==
          "renders need the whole dataset: this server holds cameras 0..9 of tiled");
  }

  // GET_DATASET streams exactly the part's cameras, and METADATA's stored bytes are theirs.
  for (auto [c, part] : {std::pair{&ca, CameraRange{0, 10}}, std::pair{&cb, CameraRange{10, 20}}}) {
    CAPTURE(part.first);
    std::uint64_t stored = 0;
    for (int camera = part.first; camera < part.end; ++camera)
      stored += s.whole->image_stored_bytes(camera);
    c->send(8, proto::GetMetadata{"tiled"});
    CHECK(as<proto::Metadata>(*c->receive()).stored_bytes == stored);
    c->send(9, proto::GetDataset{"tiled", proto::WantedEncoding::kStored});
    int next = part.first * 12;  // camera * tiles + tile, in stream order
    std::uint64_t bytes = 0;
    for (;;) {
      const auto r = c->receive();
      REQUIRE(r);
      if (std::holds_alternative<proto::DatasetEnd>(r->message)) {
        const auto& end = std::get<proto::DatasetEnd>(r->message);
        CHECK(end.images == 10);
        CHECK(end.parts == 120);
        CHECK(end.bytes == stored);
        break;
      }
      const auto& image = as<proto::ImageData>(*r);
      const int camera = s.whole->geometry().camera_index(image.camera_j, image.camera_k);
      REQUIRE(camera * 12 + s.whole->tile_grid().tile_at(image.rect.x, image.rect.y) == next);
      const auto expected = s.whole->tile_bytes(camera, next % 12);
      CHECK(std::equal(image.data.begin(), image.data.end(), expected.begin(), expected.end()));
      bytes += image.data.size();
      ++next;
    }
    CHECK(next == part.end * 12);
    CHECK(bytes == stored);
  }
  // As raw: one decoded image per held camera.
  cb.send(10, proto::GetDataset{"tiled", proto::WantedEncoding::kRaw});
  for (int camera = 10;; ++camera) {
    const auto r = cb.receive();
    REQUIRE(r);
    if (std::holds_alternative<proto::DatasetEnd>(r->message)) {
      CHECK(camera == 20);
      CHECK(std::get<proto::DatasetEnd>(r->message).images == 10);
      CHECK(std::get<proto::DatasetEnd>(r->message).parts == 10);
      break;
    }
    const auto& image = as<proto::ImageData>(*r);
    CHECK(s.whole->geometry().camera_index(image.camera_j, image.camera_k) == camera);
    CHECK(image.encoding == proto::ImageEncoding::kRaw);
    CHECK(image.data.size() == 64 * 48 * 3);
  }
  CHECK(a.stop() == 0);
  CHECK(b.stop() == 0);
}

TEST_CASE("a whole dataset, in a map or not: one part here, or the map's parts all here") {
  Split s;
  testing::ServerProcess plain(s.dir.path(), {"--dataset", (s.dir / "tiled").string()});
  testing::Connection c(plain.port());
  c.hello();
  c.send(1, proto::GetHolders{"tiled"});
  CHECK(as<proto::Holders>(*c.receive()).parts == std::vector<proto::HolderPart>{{0, 20, 1, {}}});

  const fs::path map = s.map("map.json", two_part_map(7001, 7002, 7003));
  testing::ServerProcess mapped(
      s.dir.path(), {"--dataset", (s.dir / "tiled").string(), "--partition-map", map.string()});
  testing::Connection m(mapped.port());
  m.hello();
  m.send(1, proto::GetHolders{"tiled"});
  const auto reply = m.receive();
  REQUIRE(reply);
  const auto& h = as<proto::Holders>(*reply);
  REQUIRE(h.parts.size() == 2);
  CHECK(h.parts[0].here == 1);
  CHECK(h.parts[1].here == 1);
  CHECK(h.parts[1].servers == std::vector<std::string>{"127.0.0.1:7002", "127.0.0.1:7003"});
  m.send(2, proto::GetImage{"tiled", 3, 2, {}, proto::WantedEncoding::kStored});
  CHECK(std::holds_alternative<proto::ImageData>(m.receive()->message));
}

TEST_CASE("bad partition maps and parts without one are refused at start-up, saying why") {
  Split s;
  const std::string lfserver = testing::program("lfserver");
  const auto start = [&](const std::string& dataset, const std::string& map_text) {
    std::string command = lfserver + " --port 0 --dataset '" + dataset + "'";
    if (!map_text.empty())
      command += " --partition-map '" + s.map("bad.json", map_text).string() + "'";
    return testing::run_command(command);
  };
  const std::string part1 = s.parts[0].string();
  const std::string good_servers = R"("servers": ["h:1"])";
  const struct {
    const char* name;
    std::string dataset, map, message;
  } cases[] = {
      {"no map for a part", part1, "",
       "dataset tiled is a part of a larger dataset (cameras [0, 10) of 20): a partition map is "
       "needed to say which servers hold the others (--partition-map FILE)"},
      {"no entry for a part", part1,
       R"({"datasets": {"other": [{"cameras": [0, 4], )" + good_servers + "}]}}",
       "bad.json has no entry \"tiled\")"},
      {"not JSON", part1, "{oops", "bad.json: is not valid JSON"},
      {"unknown field", part1, R"({"datasets": {}, "servers": 1})",
       "bad.json: servers: is not a known field"},
      {"a gap", part1,
       R"({"datasets": {"tiled": [{"cameras": [0, 10], )" + good_servers +
           R"(}, {"cameras": [12, 20], )" + good_servers + "}]}}",
       "bad.json: datasets.tiled[1].cameras: starts at camera 12, but the part before it ends at "
       "10 (the parts must cover the cameras in order, without gaps or overlaps)"},
      {"an overlap", part1,
       R"({"datasets": {"tiled": [{"cameras": [0, 10], )" + good_servers +
           R"(}, {"cameras": [8, 20], )" + good_servers + "}]}}",
       "datasets.tiled[1].cameras: starts at camera 8, but the part before it ends at 10"},
      {"not from 0", part1,
       R"({"datasets": {"tiled": [{"cameras": [1, 20], )" + good_servers + "}]}}",
       "datasets.tiled[0].cameras: starts at camera 1, not 0"},
      {"short of the grid", part1,
       R"({"datasets": {"tiled": [{"cameras": [0, 10], )" + good_servers +
           R"(}, {"cameras": [10, 19], )" + good_servers + "}]}}",
       "bad.json: datasets.tiled: the parts end at camera 19, the served dataset has 20 cameras "
       "(5x4)"},
      {"part not in the map", part1,
       R"({"datasets": {"tiled": [{"cameras": [0, 5], )" + good_servers +
           R"(}, {"cameras": [5, 20], )" + good_servers + "}]}}",
       "bad.json: datasets.tiled: no part is [0, 10), the cameras " + part1 + " holds"},
      {"empty range", part1,
       R"({"datasets": {"tiled": [{"cameras": [0, 0], )" + good_servers + "}]}}",
       "datasets.tiled[0].cameras: [0, 0) is not a range of cameras"},
      {"no servers", part1, R"({"datasets": {"tiled": [{"cameras": [0, 20], "servers": []}]}})",
       "datasets.tiled[0].servers: must be a non-empty array"},
      {"bad server", part1,
       R"({"datasets": {"tiled": [{"cameras": [0, 20], "servers": ["h:99999"]}]}})",
       "datasets.tiled[0].servers[0]: \"h:99999\" has no port 1..65535 after its ':'"},
  };
  for (const auto& c : cases) {
    CAPTURE(c.name);
    const auto r = start(c.dataset, c.map);
    CHECK(r.exit_code == 1);
    CHECK_MESSAGE(r.output.find(c.message) != std::string::npos, r.output);
  }
  const auto missing =
      testing::run_command(lfserver + " --port 0 --dataset '" + part1 + "' --partition-map '" +
                           (s.dir / "none.json").string() + "'");
  CHECK(missing.exit_code == 1);
  CHECK(missing.output.find("none.json") != std::string::npos);
}

TEST_CASE("HTTP on a part: held tiles at the whole's URLs and tags, 404 naming the holders") {
  Split s;
  server::Catalog catalog;
  catalog.add("tiled", std::make_unique<Dataset>(Dataset::open(s.parts[1])));
  const server::PartitionMap map =
      server::load_partition_map(s.map("map.json", two_part_map(7001, 7002, 7003)));
  server::apply_partition_map(map, s.dir / "map.json", catalog);
  const auto get = [&](const std::string& target) {
    server::HttpRequest r(http::verb::get, target, 11);
    r.set(http::field::host, "127.0.0.1:8080");
    return server::answer_dataset(r, catalog, "lfserver");
  };
  const auto held = get("/datasets/tiled/cameras/0/2/tiles/1/1?v=" + s.whole->version());
  REQUIRE(held.result() == http::status::ok);
  const auto expected = s.whole->tile_bytes(10, 5);
  CHECK(held.body() == std::string(expected.begin(), expected.end()));
  CHECK(held[http::field::etag] ==
        fmt::format("\"{:08x}-{}\"", s.whole->tile_crc(10, 5), s.whole->version()));
  const auto other = get("/datasets/tiled/cameras/4/1/tiles/0/0");
  CHECK(other.result() == http::status::not_found);
  CHECK(other.body().find("dataset tiled: camera (4, 1) is held by 127.0.0.1:7001") !=
        std::string::npos);
  const auto manifest = get("/datasets/tiled/manifest.json");
  REQUIRE(manifest.result() == http::status::ok);
  CHECK(manifest.body() == read_text_file(s.parts[1] / kManifestFile));
  CHECK(manifest[http::field::etag] == "\"" + catalog.at(0).dataset->manifest_version() + "\"");
}

TEST_CASE("the example partition map is a valid map of the Lego Knights' 289 cameras") {
  const server::PartitionMap map =
      server::load_partition_map(testing::source_dir() / "configs" / "partition.example.json");
  REQUIRE(map.count("knights") == 1);
  const auto& parts = map.at("knights");
  REQUIRE(parts.size() == 2);
  SlabGeometry knights;
  knights.cameras_u = knights.cameras_v = 17;
  CHECK(parts[0].cameras == split_range(knights, 2, 1));  // what lfgen split writes
  CHECK(parts[1].cameras == split_range(knights, 2, 2));
  CHECK(parts[1].servers.size() == 2);
}

}  // namespace
}  // namespace lf
