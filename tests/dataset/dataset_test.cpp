#include "dataset/dataset.h"

#include <fstream>

#include "common/error.h"
#include "common/file_io.h"
#include "common/image_metrics.h"
#include "dataset/decoded.h"
#include "dataset/pack_format.h"
#include "testing/testing.h"

namespace lf {
namespace {

namespace fs = std::filesystem;

DatasetSpec small_spec(Encoding encoding, int tile_size) {
  DatasetSpec spec;
  SlabGeometry& g = spec.geometry;
  g.cameras_u = 4;
  g.cameras_v = 3;
  g.image_width = 30;
  g.image_height = 20;
  g.pixel_pitch_s = 2.0 / 30;
  g.pixel_pitch_t = 2.0 / 20;
  spec.encoding = encoding;
  spec.jpeg_quality = 95;
  spec.subsampling = ChromaSubsampling::k444;
  spec.tile_size = tile_size;
  spec.background = {1, 2, 3};
  spec.provenance = {{"generator", "test"}, {"note", "hello"}};
  return spec;
}

std::vector<Image> images_for(const DatasetSpec& spec, bool smooth) {
  std::vector<Image> images;
  for (int c = 0; c < spec.geometry.camera_count(); ++c) {
    const auto seed = static_cast<std::uint64_t>(c + 1);
    images.push_back(
        smooth ? testing::smooth_image(spec.geometry.image_width, spec.geometry.image_height, seed)
               : testing::noise_image(spec.geometry.image_width, spec.geometry.image_height, seed));
  }
  return images;
}

void write_dataset(const fs::path& dir, const DatasetSpec& spec, const std::vector<Image>& images) {
  DatasetWriter writer(dir, spec, false);
  // Out of order, as parallel acquisition adds them.
  for (int c = spec.geometry.camera_count() - 1; c >= 0; --c)
    writer.add_image(c, images[static_cast<std::size_t>(c)]);
  writer.commit();
}

TEST_CASE("raw datasets round trip exactly, whole or tiled") {
  for (const int tile_size : {0, 8, 64}) {
    CAPTURE(tile_size);
    testing::TempDir dir;
    const DatasetSpec spec = small_spec(Encoding::kRaw, tile_size);
    const auto images = images_for(spec, false);
    write_dataset(dir / "ds", spec, images);
    const Dataset d = Dataset::open(dir / "ds");
    CHECK(d.geometry().cameras_u == 4);
    CHECK(d.geometry().image_height == 20);
    CHECK(d.spec().background == Rgb8{1, 2, 3});
    CHECK(d.spec().provenance["note"] == "hello");
    CHECK(d.tiled() == (tile_size > 0));
    CHECK(d.tile_grid().count() == (tile_size == 8 ? 12 : 1));
    const DecodedLightField decoded = decode_all(d, 2);
    for (int c = 0; c < spec.geometry.camera_count(); ++c) {
      CHECK(decoded.images[static_cast<std::size_t>(c)].pixels ==
            images[static_cast<std::size_t>(c)].pixels);
    }
  }
}

TEST_CASE("a dataset's focus (where its scene lies) round trips, and is optional") {
  testing::TempDir dir;
  DatasetSpec spec = small_spec(Encoding::kRaw, 0);
  const auto images = images_for(spec, false);
  write_dataset(dir / "plain", spec, images);
  CHECK_FALSE(Dataset::open(dir / "plain").spec().focus.has_value());
  CHECK_FALSE(Dataset::open(dir / "plain").spec().recommended_focal_depth().has_value());
  spec.focus = scene_focus_of_depths(3.5, 4.75);
  write_dataset(dir / "focused", spec, images);
  const Dataset d = Dataset::open(dir / "focused");
  REQUIRE(d.spec().focus.has_value());
  CHECK(*d.spec().focus == *spec.focus);
  CHECK(d.spec().recommended_focal_depth() == spec.focus->recommended_depth);
}

TEST_CASE("JPEG datasets: stored tiles are JPEG files that decode into their place") {
  testing::TempDir dir;
  const DatasetSpec spec = small_spec(Encoding::kJpeg, 16);
  const auto images = images_for(spec, true);
  write_dataset(dir / "ds", spec, images);
  const Dataset d = Dataset::open(dir / "ds");
  CHECK(d.spec().jpeg_quality == 95);
  JpegCodec codec;
  Image whole;
  d.decode_image(5, whole, codec);
  CHECK(compare_images(whole, images[5]).psnr_db > 35);
  for (int t = 0; t < d.tile_grid().count(); ++t) {
    const auto bytes = d.tile_bytes(5, t);
    REQUIRE(bytes.size() > 2);
    CHECK(bytes[0] == 0xFF);
    CHECK(bytes[1] == 0xD8);
    Image raster(30, 20);
    d.decode_tile_into(5, t, raster.pixels.data(), codec);
    const TileRect r = d.tile_grid().rect(t);
    CHECK(crop(raster, r.x, r.y, r.width, r.height).pixels ==
          crop(whole, r.x, r.y, r.width, r.height).pixels);
  }
}

struct Corruption {
  const char* name;
  std::function<void(const fs::path&)> apply;
  const char* message;
};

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

TEST_CASE("damaged datasets are refused with an error naming the file and the problem") {
  const DatasetSpec spec = small_spec(Encoding::kRaw, 8);
  const auto images = images_for(spec, false);
  const std::uint64_t data_start = detail::pack_data_start(12 * 12);
  const std::vector<Corruption> cases = {
      {"no manifest", [](const fs::path& d) { fs::remove(d / kManifestFile); },
       "manifest.json is missing"},
      {"no pack", [](const fs::path& d) { fs::remove(d / kPackFile); }, "images.pack is missing"},
      {"truncated pack",
       [](const fs::path& d) {
         fs::resize_file(d / kPackFile, fs::file_size(d / kPackFile) - 100);
       },
       "(truncated)"},
      {"flipped data byte", [&](const fs::path& d) { flip_byte(d / kPackFile, data_start + 1000); },
       "is corrupt (checksum mismatch)"},
      {"flipped signature", [](const fs::path& d) { flip_byte(d / kPackFile, 2); },
       "no LFPACK01 signature"},
      {"overlapping table entries",
       [](const fs::path& d) {
         // Point entry 1 at entry 0's bytes.
         auto bytes = read_file(d / kPackFile);
         std::copy_n(&bytes[detail::kPackHeaderBytes], 8,
                     &bytes[detail::kPackHeaderBytes + detail::kPackEntryBytes]);
         write_file_atomic(d / kPackFile, bytes);
       },
       "overlapping entries"},
      {"manifest not JSON",
       [](const fs::path& d) { write_file_atomic(d / kManifestFile, std::string_view("{oops")); },
       "is not valid JSON"},
      {"wrong type",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["geometry"]["cameras"][0] = "four"; });
       },
       "geometry.cameras[0]: must be an integer"},
      {"unknown field",
       [](const fs::path& d) { edit_manifest(d, [](auto& m) { m["colour"] = 1; }); },
       "colour: is not a known field"},
      {"missing field",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["geometry"].erase("focal_distance"); });
       },
       "geometry.focal_distance: is missing"},
      {"NaN spacing",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["geometry"]["camera_spacing"][0] = -1.0; });
       },
       "camera spacing must be positive"},
      {"image list short",
       [](const fs::path& d) { edit_manifest(d, [](auto& m) { m["images"].erase(0); }); },
       "images: has 11 entries, the 4x3 grid needs 12"},
      {"grid disagrees with pack",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) {
           m["geometry"]["cameras"][0] = 5;
           for (int j = 0; j < 3; ++j)
             m["images"].push_back({{"camera", {4, j}}, {"bytes", 1800}, {"crc32", "00000000"}});
         });
       },
       "holds 12 images, the manifest's grid has 15"},
      {"checksum changed",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["images"][3]["crc32"] = "00000000"; });
       },
       "does not match its checksum in manifest.json"},
      {"duplicate camera",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["images"][1]["camera"] = {0, 0}; });
       },
       "is listed twice"},
      {"future version",
       [](const fs::path& d) { edit_manifest(d, [](auto& m) { m["version"] = 7; }); },
       "version: 7 is not supported"},
      {"focus without a range",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) { m["focus"] = {{"recommended_depth", 4.0}}; });
       },
       "focus.depth_range"},
      {"focus range upside down",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) {
           m["focus"] = {{"recommended_depth", 4.0}, {"depth_range", {5.0, 3.0}}};
         });
       },
       "0 < nearest <= farthest"},
      {"focus behind the cameras",
       [](const fs::path& d) {
         edit_manifest(d, [](auto& m) {
           m["focus"] = {{"recommended_depth", -4.0}, {"depth_range", {3.0, 5.0}}};
         });
       },
       "positive recommended depth"},
  };
  for (const Corruption& c : cases) {
    CAPTURE(c.name);
    testing::TempDir dir;
    write_dataset(dir / "ds", spec, images);
    REQUIRE_NOTHROW(Dataset::open(dir / "ds"));
    c.apply(dir / "ds");
    CHECK_THROWS_WITH_AS(Dataset::open(dir / "ds"), doctest::Contains(c.message), Error);
    CHECK_THROWS_WITH_AS(Dataset::open(dir / "ds"),
                         doctest::Contains((dir / "ds").string().c_str()), Error);
  }
  testing::TempDir dir;
  CHECK_THROWS_WITH_AS(Dataset::open(dir / "nothing"), doctest::Contains("does not exist"), Error);
}

TEST_CASE("structure-only verification skips checksums, full verification catches them") {
  testing::TempDir dir;
  const DatasetSpec spec = small_spec(Encoding::kRaw, 0);
  write_dataset(dir / "ds", spec, images_for(spec, false));
  flip_byte(dir / "ds" / kPackFile, detail::pack_data_start(12) + 10);
  CHECK_NOTHROW(Dataset::open(dir / "ds", Verify::kStructure));
  CHECK_THROWS_WITH_AS(Dataset::open(dir / "ds"), doctest::Contains("checksum"), Error);
}

TEST_CASE("a corrupt JPEG tile with a valid table is refused at open") {
  testing::TempDir dir;
  const DatasetSpec spec = small_spec(Encoding::kJpeg, 0);
  write_dataset(dir / "ds", spec, images_for(spec, true));
  flip_byte(dir / "ds" / kPackFile, detail::pack_data_start(12) + 1);  // breaks the SOI marker
  CHECK_THROWS_WITH_AS(Dataset::open(dir / "ds", Verify::kStructure),
                       doctest::Contains("tile 0: not a valid JPEG"), Error);
}

TEST_CASE("the writer is atomic and checks what it is given") {
  testing::TempDir dir;
  const DatasetSpec spec = small_spec(Encoding::kRaw, 0);
  const auto images = images_for(spec, false);
  {
    DatasetWriter writer(dir / "ds", spec, false);
    writer.add_image(0, images[0]);
    CHECK_THROWS_WITH_AS(writer.add_image(0, images[0]), doctest::Contains("added twice"), Error);
    CHECK_THROWS_WITH_AS(writer.add_image(1, Image(3, 3)), doctest::Contains("is 3x3"), Error);
    CHECK_THROWS_WITH_AS(writer.commit(), doctest::Contains("camera (1,0) has no image"), Error);
  }
  CHECK_FALSE(fs::exists(dir / "ds"));
  CHECK(fs::is_empty(dir.path()));
  write_dataset(dir / "ds", spec, images);
  CHECK_THROWS_WITH_AS(DatasetWriter(dir / "ds", spec, false), doctest::Contains("already exists"),
                       Error);
  DatasetSpec bad = spec;
  bad.tile_size = 3;
  CHECK_THROWS_WITH_AS(DatasetWriter(dir / "other", bad, false), doctest::Contains("tile size"),
                       Error);
}

TEST_CASE("encoded JPEG files are stored byte for byte in untiled JPEG datasets only") {
  testing::TempDir dir;
  const DatasetSpec spec = small_spec(Encoding::kJpeg, 0);
  const auto images = images_for(spec, true);
  std::vector<std::vector<std::uint8_t>> files;
  {
    DatasetWriter writer(dir / "ds", spec, false);
    for (int c = 0; c < spec.geometry.camera_count(); ++c) {
      files.push_back(
          encode_jpeg(images[static_cast<std::size_t>(c)], 70, ChromaSubsampling::k420));
      writer.add_encoded_image(c, files.back());
    }
    CHECK_THROWS_WITH_AS(writer.add_encoded_image(0, encode_jpeg(Image(8, 8), 70)),
                         doctest::Contains("is 8x8"), Error);
    const std::vector<std::uint8_t> garbage = {1, 2, 3};
    CHECK_THROWS_WITH_AS(writer.add_encoded_image(0, garbage),
                         doctest::Contains("not a valid JPEG"), Error);
    writer.commit();
  }
  const Dataset d = Dataset::open(dir / "ds");
  for (int c = 0; c < d.geometry().camera_count(); ++c) {
    const auto stored = d.tile_bytes(c, 0);
    CHECK(std::vector<std::uint8_t>(stored.begin(), stored.end()) ==
          files[static_cast<std::size_t>(c)]);
  }
  DatasetWriter tiled(dir / "tiled", small_spec(Encoding::kJpeg, 16), false);
  CHECK_THROWS_WITH_AS(tiled.add_encoded_image(0, files[0]),
                       doctest::Contains("untiled JPEG dataset"), Error);
}

// ---- Parts ----------------------------------------------------------------------------------

TEST_CASE("split ranges: whole rows when there are at most V parts, else near-equal counts") {
  const SlabGeometry g = small_spec(Encoding::kRaw, 0).geometry;  // 4x3 cameras
  CHECK(split_range(g, 2, 1) == CameraRange{0, 4});
  CHECK(split_range(g, 2, 2) == CameraRange{4, 12});
  for (int i = 1; i <= 3; ++i) CHECK(split_range(g, 3, i) == CameraRange{4 * (i - 1), 4 * i});
  const std::vector<int> bounds = {0, 2, 4, 7, 9, 12};  // floor(i * 12 / 5)
  for (int i = 1; i <= 5; ++i) {
    CHECK(split_range(g, 5, i) == CameraRange{bounds[i - 1], bounds[i]});
  }
  CHECK(split_range(g, 12, 12) == CameraRange{11, 12});
  CHECK_THROWS_WITH_AS(split_range(g, 1, 1), "cannot split 12 cameras into 1 parts (2..12)", Error);
  CHECK_THROWS_WITH_AS(split_range(g, 13, 1), "cannot split 12 cameras into 13 parts (2..12)",
                       Error);
  CHECK_THROWS_WITH_AS(split_range(g, 3, 4), "part 4 is not one of 1..3", Error);
}

TEST_CASE("parts hold their cameras' stored tiles byte for byte and refuse the others") {
  for (const Encoding encoding : {Encoding::kRaw, Encoding::kJpeg}) {
    for (const int parts : {2, 3}) {
      CAPTURE(to_string(encoding));
      CAPTURE(parts);
      testing::TempDir dir;
      const DatasetSpec spec = small_spec(encoding, 16);
      write_dataset(dir / "ds", spec, images_for(spec, encoding == Encoding::kJpeg));
      const Dataset whole = Dataset::open(dir / "ds");
      CHECK_FALSE(whole.is_part());
      CHECK(whole.part() == CameraRange{0, 12});
      CHECK(whole.manifest_version() == whole.version());
      std::uint64_t stored = 0;
      for (int i = 1; i <= parts; ++i) {
        CAPTURE(i);
        const CameraRange range = split_range(whole.geometry(), parts, i);
        const fs::path path = dir / ("ds.part-" + std::to_string(i));
        int progress = 0;
        write_dataset_part(whole, range, path, false, [&] { ++progress; });
        CHECK(progress == range.count());
        const Dataset part = Dataset::open(path);
        CHECK(part.is_part());
        CHECK(part.part() == range);
        CHECK(part.version() == whole.version());
        CHECK(part.manifest_version() != whole.version());
        CHECK(part.pack_bytes() < whole.pack_bytes());
        for (int c = 0; c < 12; ++c) {
          CAPTURE(c);
          CHECK(part.holds(c) == range.contains(c));
          CHECK(part.image_crc(c) == whole.image_crc(c));
          if (!part.holds(c)) {
            CHECK(part.image_stored_bytes(c) == 0);
            CHECK_THROWS_WITH_AS(part.tile_bytes(c, 0), doctest::Contains("is not held here"),
                                 Error);
            CHECK_THROWS_AS(part.tile_crc(c, 1), Error);
            JpegCodec codec;
            Image out;
            CHECK_THROWS_WITH_AS(part.decode_image(c, out, codec),
                                 doctest::Contains("is not held here"), Error);
            continue;
          }
          CHECK(part.image_stored_bytes(c) == whole.image_stored_bytes(c));
          stored += part.image_stored_bytes(c);
          for (int t = 0; t < part.tile_grid().count(); ++t) {
            const auto a = part.tile_bytes(c, t), b = whole.tile_bytes(c, t);
            CHECK(std::equal(a.begin(), a.end(), b.begin(), b.end()));
            CHECK(part.tile_crc(c, t) == whole.tile_crc(c, t));
          }
        }
        // A part of a part is not made.
        CHECK_THROWS_WITH_AS(write_dataset_part(part, range, dir / "again", false),
                             doctest::Contains("is already a part"), Error);
      }
      std::uint64_t whole_stored = 0;
      for (int c = 0; c < 12; ++c) whole_stored += whole.image_stored_bytes(c);
      CHECK(stored == whole_stored);
    }
  }
}

TEST_CASE("corrupt parts are refused with an error naming the field") {
  const DatasetSpec spec = small_spec(Encoding::kRaw, 8);
  const auto images = images_for(spec, false);
  const auto part_field = [](nlohmann::json value) {
    return [value](const fs::path& d) { edit_manifest(d, [&](auto& m) { m["part"] = value; }); };
  };
  const std::vector<Corruption> cases = {
      {"first not before end", part_field({{"cameras", {4, 4}}, {"whole_version", "0123abcd"}}),
       "part.cameras: first 4 is not before end 4"},
      {"end past the grid", part_field({{"cameras", {4, 13}}, {"whole_version", "0123abcd"}}),
       "part.cameras[1]: must be in [1, 12]"},
      {"negative first", part_field({{"cameras", {-1, 4}}, {"whole_version", "0123abcd"}}),
       "part.cameras[0]: must be in [0, 11]"},
      {"every camera", part_field({{"cameras", {0, 12}}, {"whole_version", "0123abcd"}}),
       "part.cameras: [0, 12) is every camera"},
      {"bad whole version", part_field({{"cameras", {4, 12}}, {"whole_version", "XYZ"}}),
       "part.whole_version: must be 8 lowercase hex digits"},
      {"missing whole version", part_field({{"cameras", {4, 12}}}),
       "part.whole_version: is missing"},
      {"unknown part field",
       part_field({{"cameras", {4, 12}}, {"whole_version", "0123abcd"}, {"servers", 2}}),
       "part.servers: is not a known field"},
      {"cameras outside the part with entries",
       part_field({{"cameras", {4, 12}}, {"whole_version", "0123abcd"}}),
       "camera (0,0) tile 0 has an entry"},
  };
  for (const Corruption& c : cases) {
    CAPTURE(c.name);
    testing::TempDir dir;
    write_dataset(dir / "ds", spec, images);
    c.apply(dir / "ds");
    CHECK_THROWS_WITH_AS(Dataset::open(dir / "ds"), doctest::Contains(c.message), Error);
  }
  // A real part whose pack has an entry for a camera it does not hold, or misses one it does.
  testing::TempDir dir;
  write_dataset(dir / "ds", spec, images);
  const Dataset whole = Dataset::open(dir / "ds");
  write_dataset_part(whole, {4, 12}, dir / "p", false);
  REQUIRE_NOTHROW(Dataset::open(dir / "p"));
  {
    auto bytes = read_file(dir / "p" / kPackFile);
    bytes[detail::kPackHeaderBytes + 8] = 1;  // camera 0 tile 0: one byte
    write_file_atomic(dir / "p" / kPackFile, bytes);
    CHECK_THROWS_WITH_AS(Dataset::open(dir / "p"),
                         doctest::Contains("camera (0,0) tile 0 has an entry (offset 0, 1 bytes) "
                                           "but is outside the part's cameras [4, 12)"),
                         Error);
  }
  write_dataset_part(whole, {4, 12}, dir / "q", false);
  edit_manifest(dir / "q", [](auto& m) { m["part"]["cameras"][0] = 3; });
  CHECK_THROWS_WITH_AS(Dataset::open(dir / "q"),
                       doctest::Contains("camera (3,0) tile 0 lies outside the file"), Error);
}

}  // namespace
}  // namespace lf
