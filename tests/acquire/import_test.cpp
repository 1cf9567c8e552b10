// Importing folders of camera images: a small self-made folder (tiny images written by the
// codecs, jittered positions in the names) for the always-on tests, the Stanford archive's Lego
// Knights where the shared data is present.
#include "acquire/import.h"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "codec/image_file.h"
#include "codec/jpeg.h"
#include "codec/png.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/image_metrics.h"
#include "dataset/decoded.h"
#include "testing/testing.h"

namespace lf {
namespace {

namespace fs = std::filesystem;

// A fake gantry capture: rows x cols views of w x h pixels named view_RR_CC_Y_X.<ext>, rows
// numbered top to bottom (rows go down), positions 10 units apart with a known jitter, and each
// view's pixels distinct (a smooth image seeded by its camera).
struct FakeFolder {
  testing::TempDir dir;
  fs::path folder;
  int rows, cols;

  FakeFolder(int rows_, int cols_, const std::string& ext = "png", int w = 16, int h = 12)
      : rows(rows_), cols(cols_) {
    folder = dir / "views";
    fs::create_directories(folder);
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) write_view(r, c, ext, w, h);
    }
  }
  static double jitter(int r, int c) { return 0.3 * std::sin(1.7 * r + 2.3 * c); }
  fs::path name(int r, int c, const std::string& ext) const {
    char text[128];
    std::snprintf(text, sizeof text, "view_%02d_%02d_%.4f_%.4f.%s", r, c, -10.0 * r + jitter(c, r),
                  10.0 * c + jitter(r, c), ext.c_str());
    return folder / text;
  }
  void write_view(int r, int c, const std::string& ext, int w, int h) const {
    write_image_file(name(r, c, ext),
                     testing::smooth_image(w, h, static_cast<std::uint64_t>(r * cols + c)), 95);
  }
  ImportOptions options() const {
    ImportOptions o;
    o.folder = folder;
    o.pattern = "view_{row}_{col}_{y}_{x}.png";
    o.encoding = ImportEncoding::kRaw;
    return o;
  }
};

TEST_CASE("a folder's names become grid positions, in either orientation") {
  const FakeFolder fake(3, 4);
  ImportOptions o = fake.options();
  ImportScan scan = scan_folder(o);
  CHECK(scan.cameras_u == 4);
  CHECK(scan.cameras_v == 3);
  REQUIRE(scan.views.size() == 12);
  // Rows go down: row 2 is the bottom row k = 0; columns go right.
  CHECK(scan.views[0].row == 2);
  CHECK(scan.views[0].col == 0);
  CHECK(scan.views[11].row == 0);
  CHECK(scan.views[11].col == 3);
  o.rows_go = RowsGo::kUp;
  o.cols_go = ColsGo::kLeft;
  scan = scan_folder(o);
  CHECK(scan.views[0].row == 0);
  CHECK(scan.views[0].col == 3);
  CHECK(scan.views[1].col == 2);
  CHECK(scan.views[4].row == 1);
}

TEST_CASE("the recorded positions are fitted and the residual reported in the provenance") {
  const FakeFolder fake(3, 4);
  const ImportScan scan = scan_folder(fake.options());
  REQUIRE(scan.fit);
  // Rows go down and y = -10 row: one step of k (up a row) is +10 in y; j is +10 in x.
  CHECK(scan.fit->step_j.x == doctest::Approx(10).epsilon(0.02));
  CHECK(scan.fit->step_k.y == doctest::Approx(10).epsilon(0.02));
  CHECK(scan.fit->rms_residual > 0.05);
  CHECK(scan.fit->max_residual < 0.6);
  const DatasetSpec spec = import_spec(scan, read_view(scan.views[0]));
  const SlabGeometry& g = spec.geometry;
  CHECK(g.cameras_u == 4);
  CHECK(g.image_width == 16);
  CHECK(g.image_height == 12);
  CHECK(g.camera_spacing_u == doctest::Approx(scan.fit->spacing_j));
  // The default geometry: D = 4 x the grid's half extent, a focal rectangle as wide as the grid.
  const double half_extent = 0.5 * std::max(3 * g.camera_spacing_u, 2 * g.camera_spacing_v);
  CHECK(g.focal_distance == doctest::Approx(4 * half_extent));
  CHECK(g.pixel_pitch_s * g.image_width == doctest::Approx(2 * half_extent));
  CHECK(g.pixel_pitch_t == g.pixel_pitch_s);
  const auto& p = spec.provenance;
  CHECK(p["generator"] == "lfgen import");
  CHECK(p["source"]["pattern"] == "view_{row}_{col}_{y}_{x}.png");
  CHECK(p["source"]["views"] == 12);
  CHECK(p["source"]["rows_go"] == "down");
  CHECK(p["grid_fit"]["rms_residual"].get<double>() == doctest::Approx(scan.fit->rms_residual));
  CHECK(p["grid_fit"]["rms_residual_spacings"].get<double>() ==
        doctest::Approx(scan.fit->rms_residual / scan.fit->mean_spacing()));
  REQUIRE(p["recorded_positions"].size() == 12);
  // Recorded positions in world units lie near the grid positions: within the residual.
  for (const auto& entry : p["recorded_positions"]) {
    const Vec3 grid = g.camera_position(entry[0].get<int>(), entry[1].get<int>());
    CHECK(std::hypot(entry[2].get<double>() - grid.x, entry[3].get<double>() - grid.y) <=
          scan.fit->max_residual * 1.0001);
  }
}

TEST_CASE("an imported folder is a valid dataset holding the source pixels") {
  SUBCASE("PNG sources encoded raw") {
    const FakeFolder fake(2, 3);
    ImportOptions o = fake.options();
    o.encoding = ImportEncoding::kRaw;
    const ImportScan scan = scan_folder(o);
    const DatasetSpec spec = import_spec(scan, read_view(scan.views[0]));
    CHECK(spec.tile_size == 64);
    write_imported_dataset(scan, spec, fake.dir / "ds", false, 2);
    const Dataset d = Dataset::open(fake.dir / "ds");
    const DecodedLightField lf = decode_all(d, 2);
    for (std::size_t c = 0; c < scan.views.size(); ++c)
      CHECK(lf.images[c].pixels == read_image_file(scan.views[c].file).pixels);
  }
  SUBCASE("JPEG sources kept byte for byte") {
    const FakeFolder fake(2, 3, "jpg");
    ImportOptions o = fake.options();
    o.pattern = "view_{row}_{col}_{y}_{x}.jpg";
    o.encoding = ImportEncoding::kKeep;
    const ImportScan scan = scan_folder(o);
    const DatasetSpec spec = import_spec(scan, read_view(scan.views[0]));
    CHECK(spec.encoding == Encoding::kJpeg);
    CHECK(spec.tile_size == 0);
    CHECK(spec.subsampling == ChromaSubsampling::k444);  // write_image_file's
    CHECK(spec.jpeg_quality == 95);
    CHECK(spec.provenance["storage"]["quality_estimate_exact"] == true);
    write_imported_dataset(scan, spec, fake.dir / "ds", false, 2);
    const Dataset d = Dataset::open(fake.dir / "ds");
    for (int c = 0; c < d.geometry().camera_count(); ++c) {
      const auto stored = d.tile_bytes(c, 0);
      CHECK(std::vector<std::uint8_t>(stored.begin(), stored.end()) ==
            read_file(scan.views[static_cast<std::size_t>(c)].file));
    }
  }
}

// The error of scanning and importing `o`, or "" if it succeeds.
std::string import_error(const ImportOptions& o, const fs::path& out) {
  try {
    const ImportScan scan = scan_folder(o);
    const DatasetSpec spec = import_spec(scan, read_view(scan.views[0]));
    write_imported_dataset(scan, spec, out, true, 2);
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

TEST_CASE("bad folders give errors naming the folder or the file") {
  const FakeFolder fake(3, 3);
  const fs::path out = fake.dir / "ds";
  ImportOptions o = fake.options();
  CHECK(import_error(o, out).empty());

  o.folder = fake.dir / "nowhere";
  CHECK(import_error(o, out).find("nowhere does not exist") != std::string::npos);
  fs::create_directories(fake.dir / "empty");
  o.folder = fake.dir / "empty";
  CHECK(import_error(o, out).find("has no files matching the pattern") != std::string::npos);
  CHECK(import_error(o, out).find("(it is empty)") != std::string::npos);

  SUBCASE("a missing view") {
    fs::remove(fake.name(1, 2, "png"));
    const std::string e = import_error(fake.options(), out);
    CHECK(e.find("has no image for row 1, column 2") != std::string::npos);
    CHECK(e.find("1 of the grid's 9 views") != std::string::npos);
  }
  SUBCASE("two files for one view") {
    write_file_atomic(fake.folder / "view_01_01_0_0.png",
                      encode_png(testing::smooth_image(16, 12, 1)));
    const std::string e = import_error(fake.options(), out);
    CHECK(e.find("are both row 1, column 1") != std::string::npos);
    CHECK(e.find("view_01_01_0_0.png") != std::string::npos);
  }
  SUBCASE("mixed image sizes") {
    fs::remove(fake.name(2, 1, "png"));
    fake.write_view(2, 1, "png", 16, 13);
    const std::string e = import_error(fake.options(), out);
    CHECK(e.find(fake.name(2, 1, "png").filename().string() + " is 16x13") != std::string::npos);
    CHECK(e.find("is 16x12: all views must have one size") != std::string::npos);
  }
  SUBCASE("a file that is not an image") {
    const fs::path bad = fake.name(0, 0, "png");
    write_file_atomic(bad, std::string("not an image"));
    const std::string e = import_error(fake.options(), out);
    CHECK(e.find(bad.string() + ": not a PNG or JPEG file") != std::string::npos);
  }
  SUBCASE("a name that does not match, unless skipped") {
    write_file_atomic(fake.folder / "notes.txt", std::string("gantry log"));
    CHECK(import_error(fake.options(), out).find("notes.txt does not match the pattern") !=
          std::string::npos);
    ImportOptions skip = fake.options();
    skip.skip_unmatched = true;
    CHECK(import_error(skip, out).empty());
    CHECK(scan_folder(skip).skipped.size() == 1);
  }
  SUBCASE("a single row") {
    for (int r = 1; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) fs::remove(fake.name(r, c, "png"));
    }
    CHECK(import_error(fake.options(), out).find("form a 1 x 3 grid") != std::string::npos);
  }
  SUBCASE("keeping PNG files, and no positions without a spacing") {
    ImportOptions keep = fake.options();
    keep.encoding = ImportEncoding::kKeep;
    CHECK(import_error(keep, out).find("is not a JPEG") != std::string::npos);
    ImportOptions no_positions = fake.options();
    no_positions.encoding = ImportEncoding::kRaw;
    no_positions.pattern = "view_{row}_{col}_{*}.png";
    CHECK(import_error(no_positions, out).find("unknown placeholder") != std::string::npos);
  }
}

TEST_CASE("a spacing given on the command line stands in for recorded positions") {
  const FakeFolder fake(2, 2);
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c)
      fs::rename(fake.name(r, c, "png"),
                 fake.folder / ("cam" + std::to_string(r) + std::to_string(c) + ".png"));
  }
  ImportOptions o = fake.options();
  o.pattern = "cam{row}{col}.png";
  o.encoding = ImportEncoding::kRaw;
  const ImportScan scan = scan_folder(o);
  CHECK_FALSE(scan.fit);
  CHECK_THROWS_WITH_AS(import_spec(scan, read_view(scan.views[0])),
                       doctest::Contains("give the camera spacing"), Error);
  o.camera_spacing = 0.5;
  o.focal_distance = 3;
  o.fov_degrees = 40;
  const DatasetSpec spec = import_spec(scan_folder(o), read_view(scan.views[0]));
  CHECK(spec.geometry.camera_spacing_u == 0.5);
  CHECK(spec.geometry.focal_distance == 3);
  CHECK(spec.geometry.pixel_pitch_s * 16 ==
        doctest::Approx(2 * 3 * std::tan(20 * std::numbers::pi / 180)));
  CHECK(spec.provenance["geometry_choices"]["fov_degrees"].get<double>() == doctest::Approx(40));
}

TEST_CASE("import settings from a config, unknown keys refused") {
  const auto json =
      nlohmann::json::parse(R"({"pattern": "a_{row}_{col}.png", "rows_go": "up", "cols_go": "left",
      "camera_spacing": 2.5, "encoding": "jpeg", "quality": 80, "tile_size": 32,
      "background": "1,2,3"})");
  const ImportOptions o = import_options_from_json(json, {});
  CHECK(o.pattern == "a_{row}_{col}.png");
  CHECK(o.rows_go == RowsGo::kUp);
  CHECK(o.cols_go == ColsGo::kLeft);
  CHECK(*o.camera_spacing == 2.5);
  CHECK(o.encoding == ImportEncoding::kJpeg);
  CHECK(o.jpeg_quality == 80);
  CHECK(*o.tile_size == 32);
  CHECK(o.background == Rgb8{1, 2, 3});
  CHECK_FALSE(o.grid);
  const ImportOptions numbered = import_options_from_json(
      nlohmann::json::parse(R"({"pattern": "view_{index}.png", "grid": "9x5"})"), {});
  REQUIRE(numbered.grid);
  CHECK(numbered.grid->width == 9);
  CHECK(numbered.grid->height == 5);
  CHECK_THROWS_WITH_AS(import_options_from_json(nlohmann::json::parse(R"({"grid": "9y9"})"), {}),
                       doctest::Contains("'grid': "), Error);
  CHECK_THROWS_WITH_AS(import_options_from_json(nlohmann::json::parse(R"({"patern": "x"})"), {}),
                       "'patern': unknown setting", Error);
  CHECK_THROWS_WITH_AS(
      import_options_from_json(nlohmann::json::parse(R"({"rows_go": "sideways"})"), {}),
      doctest::Contains("not a row direction"), Error);
  CHECK_THROWS_WITH_AS(
      import_options_from_json(nlohmann::json::parse(R"({"quality": "high"})"), {}),
      doctest::Contains("wrong type"), Error);
}

TEST_CASE("the Stanford Lego Knights: 17 x 17 views, rows up, columns left, a fitted grid") {
  const fs::path folder = testing::shared_data_dir() / "stanford-lego-knights-17x17";
  if (testing::shared_data_dir().empty() || !fs::exists(folder)) {
    MESSAGE("skipped: no shared data at " << folder.string());
    return;
  }
  const fs::path config = testing::source_dir() / "configs/import/stanford-lego-knights.json";
  ImportOptions o = import_options_from_json(nlohmann::json::parse(read_text_file(config)), {});
  o.folder = folder;
  const ImportScan scan = scan_folder(o);
  CHECK(scan.cameras_u == 17);
  CHECK(scan.cameras_v == 17);
  // Camera (0, 0), bottom left, is row 00, column 16: the gantry's rows go up, its columns left.
  CHECK(scan.views[0].row == 0);
  CHECK(scan.views[0].col == 16);
  REQUIRE(scan.fit);
  CHECK(scan.fit->spacing_j == doctest::Approx(8.6).epsilon(0.05));
  CHECK(scan.fit->rms_residual / scan.fit->mean_spacing() < 0.2);
  const DatasetSpec spec = import_spec(scan, read_view(scan.views[0]));
  CHECK(spec.geometry.image_width == 256);
  CHECK(spec.encoding == Encoding::kJpeg);
  testing::TempDir dir;
  write_imported_dataset(scan, spec, dir / "knights", false, 2);
  CHECK(Dataset::open(dir / "knights").geometry().camera_count() == 289);
}

}  // namespace
}  // namespace lf
