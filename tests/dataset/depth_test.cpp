// Depth maps in datasets (docs/dataset-format.md, "Depth maps"): stored bit for bit, checked,
// refused when they are not depths, carried by parts and copies, decoded as disparity maps.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "codec/depth_tile.h"
#include "common/crc32.h"
#include "common/error.h"
#include "common/file_io.h"
#include "dataset/dataset.h"
#include "dataset/decoded.h"
#include "dataset/pack_format.h"
#include "render/depth_map.h"
#include "testing/testing.h"

namespace lf {
namespace {

namespace fs = std::filesystem;

constexpr float kInf = std::numeric_limits<float>::infinity();

DatasetSpec depth_spec(Encoding encoding, int tile_size, bool depth = true) {
  DatasetSpec spec;
  SlabGeometry& g = spec.geometry;
  g.cameras_u = 4;
  g.cameras_v = 3;
  g.image_width = 30;
  g.image_height = 20;
  g.pixel_pitch_s = 2.0 / 30;
  g.pixel_pitch_t = 2.0 / 20;
  spec.encoding = encoding;
  spec.tile_size = tile_size;
  spec.provenance = {{"generator", "test"}};
  spec.depth = depth;
  return spec;
}

// A surface of slowly varying depth, with a hole (+infinity), the extremes of float and a few
// values with every mantissa bit set: anything short of bit-exact storage shows.
std::vector<float> depth_map_for(const SlabGeometry& g, int camera) {
  std::vector<float> depth;
  for (int y = 0; y < g.image_height; ++y) {
    for (int x = 0; x < g.image_width; ++x) {
      float z = 3.5f + 0.01f * static_cast<float>(x + 2 * y + camera) +
                0.0001f * std::sin(static_cast<float>(x * y));
      if (x > 20 && y < 5) z = kInf;
      depth.push_back(z);
    }
  }
  depth[1] = std::numeric_limits<float>::denorm_min();
  depth[2] = std::numeric_limits<float>::max();
  depth[3] = std::nextafter(1.0f, 2.0f);
  depth[4] = std::bit_cast<float>(0x407fffffu);  // 3.9999998
  return depth;
}

bool bit_equal(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

std::vector<std::vector<float>> write_depth_dataset(const fs::path& dir, const DatasetSpec& spec) {
  std::vector<std::vector<float>> maps;
  DatasetWriter writer(dir, spec, false);
  for (int c = 0; c < spec.geometry.camera_count(); ++c) {
    maps.push_back(depth_map_for(spec.geometry, c));
    const auto seed = static_cast<std::uint64_t>(c + 1);
    writer.add_image(
        c, testing::noise_image(spec.geometry.image_width, spec.geometry.image_height, seed));
    if (spec.depth) writer.add_depth(c, maps.back());
  }
  writer.commit();
  return maps;
}

void flip_byte(const fs::path& file, std::uint64_t offset) {
  std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(offset));
  char c = 0;
  f.get(c);
  f.seekp(static_cast<std::streamoff>(offset));
  f.put(static_cast<char>(c ^ 0x5A));
}

void edit_manifest(const fs::path& dir, const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json m = nlohmann::json::parse(read_text_file(dir / kManifestFile));
  edit(m);
  write_file_atomic(dir / kManifestFile, m.dump());
}

TEST_CASE("depth maps round trip bit for bit, +infinity included, whole or tiled") {
  for (const int tile_size : {0, 8, 16}) {
    CAPTURE(tile_size);
    testing::TempDir dir;
    const DatasetSpec spec = depth_spec(Encoding::kRaw, tile_size);
    const auto maps = write_depth_dataset(dir / "ds", spec);
    const Dataset d = Dataset::open(dir / "ds");
    REQUIRE(d.has_depth());
    CHECK(d.depth_pack_bytes() == fs::file_size(dir / "ds" / kDepthPackFile));
    std::vector<float> out;
    for (int c = 0; c < 12; ++c) {
      CAPTURE(c);
      d.decode_depth(c, out);
      CHECK(bit_equal(out, maps[static_cast<std::size_t>(c)]));
      std::uint64_t stored = 0;
      for (int t = 0; t < d.tile_grid().count(); ++t) {
        CHECK(d.depth_tile_crc(c, t) == crc32(d.depth_tile_bytes(c, t)));
        stored += d.depth_tile_bytes(c, t).size();
      }
      CHECK(d.depth_stored_bytes(c) == stored);
    }
    // One tile on its own, into a buffer with a pitch of its own.
    const TileRect r = d.tile_grid().rect(d.tile_grid().count() - 1);
    const std::size_t pitch = static_cast<std::size_t>(r.width) + 3;
    std::vector<float> tile(pitch * static_cast<std::size_t>(r.height), -1.0f);
    d.decode_depth_tile_to(5, d.tile_grid().count() - 1, tile.data(), pitch);
    for (int y = 0; y < r.height; ++y) {
      for (int x = 0; x < r.width; ++x) {
        const float want = maps[5][static_cast<std::size_t>((r.y + y) * 30 + r.x + x)];
        CHECK(std::bit_cast<std::uint32_t>(tile[static_cast<std::size_t>(y) * pitch + x]) ==
              std::bit_cast<std::uint32_t>(want));
      }
      CHECK(tile[static_cast<std::size_t>(y) * pitch + r.width] == -1.0f);  // beyond: untouched
    }
  }
}

TEST_CASE("a dataset without depth maps has no depth field and no depth.pack") {
  testing::TempDir dir;
  write_depth_dataset(dir / "plain", depth_spec(Encoding::kJpeg, 16, false));
  write_depth_dataset(dir / "deep", depth_spec(Encoding::kJpeg, 16, true));
  CHECK_FALSE(fs::exists(dir / "plain" / kDepthPackFile));
  const auto plain = nlohmann::json::parse(read_text_file(dir / "plain" / kManifestFile));
  auto deep = nlohmann::json::parse(read_text_file(dir / "deep" / kManifestFile));
  CHECK_FALSE(plain.contains("depth"));
  REQUIRE(deep.contains("depth"));
  CHECK(deep["depth"]["file"] == "depth.pack");
  CHECK(deep["depth"]["encoding"] == "f32-shuffle-deflate");
  CHECK(deep["depth"]["images"].size() == 12);
  // The images are stored the same either way.
  deep.erase("depth");
  CHECK(deep == plain);
  CHECK(read_file(dir / "plain" / kPackFile) == read_file(dir / "deep" / kPackFile));

  const Dataset d = Dataset::open(dir / "plain");
  CHECK_FALSE(d.has_depth());
  CHECK(d.depth_pack_bytes() == 0);
  CHECK(d.depth_stored_bytes(0) == 0);
  CHECK_THROWS_WITH_AS(d.depth_tile_bytes(0, 0), "dataset plain has no depth maps", Error);
  std::vector<float> out;
  CHECK_THROWS_WITH_AS(d.decode_depth(0, out), "dataset plain has no depth maps", Error);
  CHECK(decode_all(d, 2).disparities.empty());
  CHECK(describe(d).find("no depth maps") != std::string::npos);
  CHECK(describe(Dataset::open(dir / "deep")).find("depth maps ") != std::string::npos);
}

TEST_CASE("decode_all reads depth maps as the renderer does: disparity maps") {
  testing::TempDir dir;
  const DatasetSpec spec = depth_spec(Encoding::kJpeg, 8);
  const auto maps = write_depth_dataset(dir / "ds", spec);
  const DecodedLightField lf = decode_all(Dataset::open(dir / "ds"), 2);
  REQUIRE(lf.disparities.size() == 12);
  for (std::size_t c = 0; c < 12; ++c) {
    CAPTURE(c);
    CHECK(bit_equal(lf.disparities[c], disparity_map_from_depth(spec.geometry, maps[c])));
  }
  const LightFieldView view = lf.view();
  REQUIRE(view.disparities.size() == 12);
  CHECK(view.disparities[7] == lf.disparities[7].data());
}

TEST_CASE("the manifest holds the disparities the maps hold, exactly their least and greatest") {
  testing::TempDir dir;
  const DatasetSpec spec = depth_spec(Encoding::kJpeg, 8);
  write_depth_dataset(dir / "ds", spec);
  const Dataset d = Dataset::open(dir / "ds");
  const DecodedLightField lf = decode_all(d, 2);
  float low = lf.disparities[0][0], high = low;
  for (const std::vector<float>& map : lf.disparities) {
    for (const float value : map) {
      low = std::min(low, value);
      high = std::max(high, value);
    }
  }
  CHECK(d.depth_disparity_range() == DisparityRange{low, high});
  CHECK(low < high);

  // A part says its whole's range; a dataset without depth has none.
  write_dataset_part(d, split_range(d.geometry(), 3, 1), dir / "part", false);
  CHECK(Dataset::open(dir / "part").depth_disparity_range() == d.depth_disparity_range());
  write_depth_dataset(dir / "plain", depth_spec(Encoding::kJpeg, 8, false));
  CHECK_THROWS_WITH_AS(Dataset::open(dir / "plain").depth_disparity_range(),
                       "dataset plain has no depth maps", Error);

  // The field is required, and low must not be above high.
  auto manifest = nlohmann::json::parse(read_text_file(dir / "ds" / kManifestFile));
  manifest["depth"]["disparity_range"] = {2.0, 1.0};
  write_file_atomic(dir / "ds" / kManifestFile, manifest.dump());
  CHECK_THROWS_WITH_AS(Dataset::open(dir / "ds"), doctest::Contains("depth.disparity_range"),
                       Error);
  manifest["depth"].erase("disparity_range");
  write_file_atomic(dir / "ds" / kManifestFile, manifest.dump());
  CHECK_THROWS_WITH_AS(Dataset::open(dir / "ds"), doctest::Contains("disparity_range"), Error);
}

TEST_CASE("the writer refuses values that are not depths, and a dataset missing a depth map") {
  testing::TempDir dir;
  const DatasetSpec spec = depth_spec(Encoding::kRaw, 8);
  const SlabGeometry& g = spec.geometry;
  {
    DatasetWriter writer(dir / "ds", spec, false);
    std::vector<float> depth = depth_map_for(g, 0);
    const std::size_t at = 2 * 30 + 3;  // pixel (3, 2)
    for (const float bad : {std::numeric_limits<float>::quiet_NaN(), 0.0f, -0.0f, -1.5f, -kInf}) {
      CAPTURE(bad);
      std::vector<float> wrong = depth;
      wrong[at] = bad;
      CHECK_THROWS_WITH_AS(writer.add_depth(5, wrong),
                           doctest::Contains("depth map of camera (1,1): "), Error);
      CHECK_THROWS_WITH_AS(writer.add_depth(5, wrong),
                           doctest::Contains("at pixel (3, 2) is not a depth in front of the "
                                             "cameras"),
                           Error);
    }
    CHECK_THROWS_WITH_AS(writer.add_depth(5, std::span(depth).first(10)),
                         doctest::Contains("has 10 values, the dataset's images have 600 pixels"),
                         Error);
    for (int c = 0; c < g.camera_count(); ++c) {
      writer.add_image(c, testing::noise_image(30, 20, 1));
      if (c != 6) writer.add_depth(c, depth);
    }
    CHECK_THROWS_WITH_AS(writer.add_depth(0, depth), doctest::Contains("added twice"), Error);
    CHECK_THROWS_WITH_AS(writer.commit(), doctest::Contains("camera (2,1) has no depth map"),
                         Error);
  }
  CHECK_FALSE(fs::exists(dir / "ds"));
  // Depth maps for a dataset that has none.
  DatasetWriter plain(dir / "plain", depth_spec(Encoding::kRaw, 8, false), false);
  CHECK_THROWS_WITH_AS(plain.add_depth(0, depth_map_for(g, 0)),
                       doctest::Contains("without depth maps (DatasetSpec::depth is not set)"),
                       Error);
}

TEST_CASE("damaged depth maps are refused, naming depth.pack or the manifest's depth field") {
  const DatasetSpec spec = depth_spec(Encoding::kRaw, 8);
  const std::uint64_t data_start = detail::pack_data_start(12 * 12);
  struct Case {
    const char* name;
    std::function<void(const fs::path&)> apply;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"no depth.pack", [](const fs::path& d) { fs::remove(d / kDepthPackFile); },
       "depth.pack is missing"},
      {"truncated depth.pack",
       [](const fs::path& d) {
         fs::resize_file(d / kDepthPackFile, fs::file_size(d / kDepthPackFile) - 10);
       },
       "depth.pack: is "},
      {"flipped data byte",
       [&](const fs::path& d) { flip_byte(d / kDepthPackFile, data_start + 40); },
       "depth.pack: camera"},
      {"not a zlib stream", [&](const fs::path& d) { flip_byte(d / kDepthPackFile, data_start); },
       "tile 0: is not a zlib stream"},
      {"unknown depth field",
       [](const fs::path& d) { edit_manifest(d, [](auto& m) { m["depth"]["levels"] = 2; }); },
       "depth.levels: is not a known field"},
      {"other encoding",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["depth"]["encoding"] = "f16-deflate"; });
       },
       "depth.encoding: \"f16-deflate\" is not a depth encoding"},
      {"other file",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["depth"]["file"] = "depth.bin"; });
       },
       "depth.file: must be \"depth.pack\""},
      {"depth image list short",
       [](const fs::path& d) { edit_manifest(d, [](auto& m) { m["depth"]["images"].erase(0); }); },
       "depth.images: has 11 entries"},
      {"depth checksum changed",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["depth"]["images"][3]["crc32"] = "00000000"; });
       },
       "depth.pack: camera (3,0) does not match its checksum"},
      {"depth bytes changed",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["depth"]["images"][3]["bytes"] = 1; });
       },
       "says 1"},
      {"depth not an object",
       [](const fs::path& d) { edit_manifest(d, [](auto& m) { m["depth"] = true; }); },
       "depth: must be an object"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    testing::TempDir dir;
    write_depth_dataset(dir / "ds", spec);
    REQUIRE_NOTHROW(Dataset::open(dir / "ds"));
    c.apply(dir / "ds");
    CHECK_THROWS_WITH_AS(Dataset::open(dir / "ds"), doctest::Contains(c.message), Error);
  }
}

TEST_CASE("a corrupt depth tile: its checksum at full verification, else CorruptTile at decode") {
  testing::TempDir dir;
  write_depth_dataset(dir / "ds", depth_spec(Encoding::kRaw, 0));
  // Inside camera 0's only tile, past its zlib header: the structure still holds.
  flip_byte(dir / "ds" / kDepthPackFile, detail::pack_data_start(12) + 30);
  CHECK_THROWS_WITH_AS(Dataset::open(dir / "ds"),
                       doctest::Contains("depth.pack: camera (0,0) tile 0 is corrupt (checksum "
                                         "mismatch)"),
                       Error);
  const Dataset d = Dataset::open(dir / "ds", Verify::kStructure);
  std::vector<float> out;
  CHECK_NOTHROW(d.decode_depth(1, out));
  try {
    d.decode_depth(0, out);
    FAIL("a corrupt depth tile decoded");
  } catch (const CorruptTile& e) {
    CHECK(std::string(e.what()).find("depth.pack: camera (0,0) depth tile 0: ") !=
          std::string::npos);
    CHECK(e.client_message().find("dataset ds: camera (0,0) depth tile 0: ") == 0);
    CHECK(e.client_message().find(dir.path().string()) == std::string::npos);
  }
  CHECK_THROWS_AS(decode_all(d, 2), CorruptTile);
}

TEST_CASE("a depth tile decodes only to exactly its own size") {
  const std::vector<float> values(6 * 4, 2.5f);
  const auto stored = encode_depth_tile(values.data(), 6, 4, 6);
  std::vector<float> out(64);
  CHECK_NOTHROW(decode_depth_tile(stored, 6, 4, out.data(), 6));
  CHECK(out[23] == 2.5f);
  CHECK_THROWS_WITH_AS(decode_depth_tile(stored, 6, 5, out.data(), 6),
                       "inflates to 96 bytes, a 6x5 depth tile is 120", Error);
  CHECK_THROWS_WITH_AS(decode_depth_tile(stored, 5, 4, out.data(), 5),
                       "inflates to more than the 80 bytes of a 5x4 depth tile", Error);
  auto trailing = stored;
  trailing.push_back(0);
  CHECK_THROWS_WITH_AS(decode_depth_tile(trailing, 6, 4, out.data(), 6),
                       "has 1 bytes after its deflate stream", Error);
  const std::vector<std::uint8_t> truncated(stored.begin(), stored.end() - 3);
  CHECK_THROWS_WITH_AS(decode_depth_tile(truncated, 6, 4, out.data(), 6),
                       doctest::Contains("does not inflate"), Error);
}

TEST_CASE("parts carry their cameras' depth maps byte for byte") {
  testing::TempDir dir;
  const auto maps = write_depth_dataset(dir / "ds", depth_spec(Encoding::kJpeg, 16));
  const Dataset whole = Dataset::open(dir / "ds");
  const CameraRange range = split_range(whole.geometry(), 3, 2);
  write_dataset_part(whole, range, dir / "part", false);
  const Dataset part = Dataset::open(dir / "part");
  REQUIRE(part.has_depth());
  CHECK(part.depth_pack_bytes() < whole.depth_pack_bytes());
  std::vector<float> out;
  for (int c = 0; c < 12; ++c) {
    CAPTURE(c);
    CHECK(part.depth_crc(c) == whole.depth_crc(c));
    if (!part.holds(c)) {
      CHECK(part.depth_stored_bytes(c) == 0);
      CHECK_THROWS_WITH_AS(part.depth_tile_bytes(c, 0), doctest::Contains("is not held here"),
                           Error);
      CHECK_THROWS_WITH_AS(part.decode_depth(c, out), doctest::Contains("is not held here"), Error);
      continue;
    }
    CHECK(part.depth_stored_bytes(c) == whole.depth_stored_bytes(c));
    for (int t = 0; t < part.tile_grid().count(); ++t) {
      const auto a = part.depth_tile_bytes(c, t), b = whole.depth_tile_bytes(c, t);
      CHECK(std::equal(a.begin(), a.end(), b.begin(), b.end()));
    }
    part.decode_depth(c, out);
    CHECK(bit_equal(out, maps[static_cast<std::size_t>(c)]));
  }
  // A part's depth.pack entries of cameras it does not hold must be zero, as in images.pack.
  auto bytes = read_file(dir / "part" / kDepthPackFile);
  bytes[detail::kPackHeaderBytes + 8] = 1;
  write_file_atomic(dir / "part" / kDepthPackFile, bytes);
  CHECK_THROWS_WITH_AS(Dataset::open(dir / "part"),
                       doctest::Contains("depth.pack: camera (0,0) tile 0 has an entry"), Error);
}

TEST_CASE("a dataset's images copied and depth maps added, or copied, as lfgen depth does") {
  testing::TempDir dir;
  const DatasetSpec plain_spec = depth_spec(Encoding::kJpeg, 8, false);
  write_depth_dataset(dir / "plain", plain_spec);
  const Dataset plain = Dataset::open(dir / "plain");
  DatasetSpec spec = plain.spec();
  spec.depth = true;
  std::vector<std::vector<float>> maps;
  {
    DatasetWriter writer(dir / "deep", spec, false);
    CHECK_THROWS_WITH_AS(writer.add_stored_depth(plain, 0), "dataset plain has no depth maps",
                         Error);
    for (int c = 0; c < 12; ++c) {
      writer.add_stored_image(plain, c);  // differs from the spec in depth only
      maps.push_back(depth_map_for(spec.geometry, 100 + c));
      writer.add_depth(c, maps.back());
    }
    writer.commit();
  }
  const Dataset deep = Dataset::open(dir / "deep");
  CHECK(read_file(dir / "deep" / kPackFile) == read_file(dir / "plain" / kPackFile));
  std::vector<float> out;
  deep.decode_depth(11, out);
  CHECK(bit_equal(out, maps[11]));

  // Depth maps copied byte for byte into a dataset of another image encoding, same tiles.
  DatasetSpec raw = spec;
  raw.encoding = Encoding::kRaw;
  {
    DatasetWriter writer(dir / "raw", raw, false);
    for (int c = 0; c < 12; ++c) {
      writer.add_image(c, testing::noise_image(30, 20, 9));
      writer.add_stored_depth(deep, c);
    }
    writer.commit();
  }
  CHECK(read_file(dir / "raw" / kDepthPackFile) == read_file(dir / "deep" / kDepthPackFile));
  DatasetSpec retiled = raw;
  retiled.tile_size = 16;
  DatasetWriter writer(dir / "retiled", retiled, false);
  CHECK_THROWS_WITH_AS(writer.add_stored_depth(deep, 0),
                       doctest::Contains("stores depth maps in other tiles"), Error);
}

}  // namespace
}  // namespace lf
