// Folders numbering their views row by row: a plain {index} folder with a grid shape, and the HCI
// 4D light field benchmark's layout (input_Cam000.png ..., parameters.cfg, PFM ground truth).
#include <cstdio>
#include <string>

#include "acquire/hci.h"
#include "acquire/import.h"
#include "codec/image_file.h"
#include "common/error.h"
#include "common/file_io.h"
#include "dataset/decoded.h"
#include "testing/testing.h"

namespace lf {
namespace {

namespace fs = std::filesystem;

// A solid colour per view number, distinct for every number used here.
Rgb8 colour_of(int index) {
  return {static_cast<std::uint8_t>(20 + 30 * index), static_cast<std::uint8_t>(200 - 7 * index),
          static_cast<std::uint8_t>(index % 2 == 0 ? 10 : 240)};
}

Image solid(int w, int h, Rgb8 c) {
  Image image(w, h);
  for (std::size_t i = 0; i < image.pixels.size(); i += 3) {
    image.pixels[i] = c.r;
    image.pixels[i + 1] = c.g;
    image.pixels[i + 2] = c.b;
  }
  return image;
}

// Views first .. first + count - 1, named `prefix` and the number in three digits, ".png".
struct NumberedFolder {
  testing::TempDir dir;
  fs::path folder;
  std::string prefix;

  NumberedFolder(std::string prefix_, int first, int count, int w = 16, int h = 16)
      : prefix(std::move(prefix_)) {
    folder = dir / "views";
    fs::create_directories(folder);
    for (int i = first; i < first + count; ++i) write_file_atomic(name(i), encode(w, h, i));
  }
  fs::path name(int index) const {
    char digits[16];
    std::snprintf(digits, sizeof digits, "%03d", index);
    return folder / (prefix + digits + ".png");
  }
  static std::vector<std::uint8_t> encode(int w, int h, int index);
};

std::vector<std::uint8_t> NumberedFolder::encode(int w, int h, int index) {
  testing::TempDir tmp;
  write_image_file(tmp / "v.png", solid(w, h, colour_of(index)));
  return read_file(tmp / "v.png");
}

std::string scan_error(const ImportOptions& o) {
  try {
    scan_folder(o);
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

TEST_CASE("{index}: views numbered row by row from the top left land on their cameras") {
  // A 3 x 2 grid (3 columns, 2 rows): view_000..view_002 the top row, left to right.
  for (const int first : {0, 1}) {
    CAPTURE(first);
    const NumberedFolder numbered("view_", first, 6);
    ImportOptions o;
    o.folder = numbered.folder;
    o.pattern = "view_{index}.png";
    o.grid = Size2{3, 2};
    o.encoding = ImportEncoding::kRaw;
    o.camera_spacing = 1;
    const ImportScan scan = scan_folder(o);
    CHECK(scan.cameras_u == 3);
    CHECK(scan.cameras_v == 2);
    CHECK(scan.first_index == first);
    // Camera (0, 0), bottom left, is the bottom row's first view: index first + 3.
    CHECK(scan.views[0].index == first + 3);
    CHECK(scan.views[0].row == 1);
    CHECK(scan.views[0].col == 0);
    CHECK(scan.views[5].index == first + 2);  // camera (2, 1): top right
    const DatasetSpec spec = import_spec(scan, read_view(scan.views[0]));
    CHECK(spec.provenance["source"]["indices"] == nlohmann::json({first, first + 5}));
    CHECK(spec.provenance["source"]["grid"] == nlohmann::json({3, 2}));
    write_imported_dataset(scan, spec, numbered.dir / "ds", false, 2);
    const Dataset d = Dataset::open(numbered.dir / "ds");
    const DecodedLightField lf = decode_all(d, 2);
    const SlabGeometry& g = d.geometry();
    for (int k = 0; k < 2; ++k) {
      for (int j = 0; j < 3; ++j) {
        CAPTURE(j);
        CAPTURE(k);
        const int index = first + (1 - k) * 3 + j;  // rows go down: k = 1 is row 0
        CHECK(lf.images[static_cast<std::size_t>(g.camera_index(j, k))].pixels ==
              solid(16, 16, colour_of(index)).pixels);
      }
    }
    // Rows going up and columns left mirror the placement.
    o.rows_go = RowsGo::kUp;
    o.cols_go = ColsGo::kLeft;
    CHECK(scan_folder(o).views[0].index == first + 2);
  }
}

TEST_CASE("{index}: a missing grid shape, an index beyond it, missing views are named") {
  const NumberedFolder numbered("view_", 0, 6);
  ImportOptions o;
  o.folder = numbered.folder;
  o.pattern = "view_{index}.png";
  CHECK(scan_error(o) ==
        "the pattern 'view_{index}.png' numbers views with {index}: give the grid's shape (--grid "
        "COLSxROWS)");
  o.grid = Size2{3, 1};
  CHECK(scan_error(o).find("grid 3x1: a light field needs 2..4096 columns and rows") !=
        std::string::npos);
  o.grid = Size2{2, 2};
  CHECK(scan_error(o) == numbered.name(4).string() +
                             ": index 4 is beyond the 2x2 grid (its views are numbered 0..3)");
  o.grid = Size2{3, 3};
  CHECK(scan_error(o) == "folder " + numbered.folder.string() +
                             " has no image for indices 6, 7, 8 (3 of the 3x3 grid's 9 views, "
                             "numbered 0..8, are missing)");
  o.grid = Size2{3, 2};
  fs::remove(numbered.name(4));
  CHECK(scan_error(o).find("has no image for index 4 (1 of the 3x2 grid's 6 views") !=
        std::string::npos);
  write_file_atomic(numbered.name(4), NumberedFolder::encode(16, 16, 4));
  write_file_atomic(numbered.folder / "view_4.png", NumberedFolder::encode(16, 16, 4));
  CHECK(scan_error(o).find("are both index 4") != std::string::npos);
  fs::remove(numbered.folder / "view_4.png");
  CHECK(scan_error(o).empty());

  ImportOptions named = o;
  named.pattern = "view_{row}{col}.png";
  CHECK(scan_error(named) ==
        "a grid shape is for patterns with {index}; 'view_{row}{col}.png' names rows and columns");
  named.pattern = "view_{row}{index}.png";
  CHECK(scan_error(named).find("has {index} and {row} or {col}") != std::string::npos);
}

// A 3 x 2 benchmark-style folder: parameters.cfg, input_CamNNN.png, a disparity map.
struct HciFolder : NumberedFolder {
  HciFolder() : NumberedFolder("input_Cam", 0, 6, 16, 12) {
    write_file_atomic(folder / kHciParameters, std::string(R"([intrinsics]
focal_length_mm = 100
image_resolution_x_px = 16
image_resolution_y_px = 12
sensor_size_mm = 35
fstop = 100

[extrinsics]
num_cams_x = 3
num_cams_y = 2
baseline_mm = 90
focus_distance_m = 8
center_cam_x_m = 0.5
center_cam_rx_rad = 1.2

[meta]
disp_min = -1.5
disp_max = 1.5
frustum_disp_min = -1.8
frustum_disp_max = 1.8
depth_map_scale = 100
)"));
    FloatImage disparity;
    disparity.width = 16;
    disparity.height = 12;
    disparity.values.assign(16 * 12, 0.25f);
    disparity.values[7] = -1.25f;
    write_file_atomic(folder / "gt_disp_lowres.pfm", encode_pfm(disparity));
    write_file_atomic(folder / "valid_mask.png", encode(16, 12, 0));
  }
};

TEST_CASE("HCI layout: the grid and geometry from parameters.cfg, in metres") {
  const HciFolder hci;
  CHECK(is_hci_folder(hci.folder));
  CHECK_FALSE(is_hci_folder(hci.dir.path()));
  const HciParameters p = read_hci_parameters(hci.folder / kHciParameters);
  CHECK(p.cameras_x == 3);
  CHECK(p.cameras_y == 2);
  CHECK(p.disparity_min == -1.5);
  CHECK(p.disparity_max == 1.5);
  ImportOptions base;
  base.folder = hci.folder;
  base.encoding = ImportEncoding::kRaw;
  const ImportOptions o = hci_import_options(p, base);
  const ImportScan scan = scan_folder(o);
  CHECK(scan.skipped.size() == 3);  // parameters.cfg, the disparity map, the mask
  CHECK(scan.views[0].index == 3);  // camera (0, 0): the bottom row's left view
  CHECK(scan.views[5].index == 2);  // camera (2, 1): the top row's right view
  const std::vector<HciGroundTruth> gt = read_hci_ground_truth(hci.folder);
  REQUIRE(gt.size() == 1);
  CHECK(gt[0].file.filename() == "gt_disp_lowres.pfm");
  CHECK(gt[0].range.min == -1.25f);
  CHECK(gt[0].range.max == 0.25f);

  DatasetSpec spec = import_spec(scan, read_view(scan.views[0]));
  add_hci_provenance(spec, p, gt);
  const SlabGeometry& g = spec.geometry;
  CHECK(g.cameras_u == 3);
  CHECK(g.cameras_v == 2);
  CHECK(g.camera_spacing_u == doctest::Approx(0.09));
  CHECK(g.camera_spacing_v == doctest::Approx(0.09));
  CHECK(g.focal_distance == 8);
  // 35 mm over 16 px on the sensor, magnified by focus distance / focal length = 8 m / 100 mm.
  CHECK(g.pixel_pitch_s == doctest::Approx(35.0 / 16 * 8 / 100));
  CHECK(g.pixel_pitch_t == g.pixel_pitch_s);
  const auto& h = spec.provenance["hci"];
  CHECK(h["disparity_range"] == nlohmann::json({-1.5, 1.5}));
  CHECK(h["baseline_mm"] == 90);
  CHECK(h["ground_truth"][0]["range"] == nlohmann::json({-1.25, 0.25}));
  CHECK(spec.provenance["geometry_choices"]["units"] == "metres");
  // Zero disparity at the focus distance: a point on the focal plane is seen by every camera at
  // the same pixel, and HCI's disparity of a point at depth Z, b f (1/Z - 1/D) / p_sensor, is the
  // shift between neighbouring views of the slab in focal-plane pixels.
  const double depth = 5.0, sensor_pitch_m = 35e-3 / 16, focal_m = 0.1;
  const double hci_disparity = 0.09 * focal_m * (1 / depth - 1 / 8.0) / sensor_pitch_m;
  const double slab_shift =
      g.camera_spacing_u * (g.focal_distance - depth) / depth / g.pixel_pitch_s;
  CHECK(slab_shift == doctest::Approx(hci_disparity));

  write_imported_dataset(scan, spec, hci.dir / "ds", false, 2);
  const DecodedLightField lf = decode_all(Dataset::open(hci.dir / "ds"), 2);
  CHECK(lf.images[0].pixels == solid(16, 12, colour_of(3)).pixels);
}

TEST_CASE("HCI layout: malformed and incomplete parameters name the file and the line or key") {
  const HciFolder hci;
  const fs::path cfg = hci.folder / kHciParameters;
  const std::string text = read_text_file(cfg);
  const auto error_with = [&](const std::string& from, const std::string& to) {
    std::string changed = text;
    changed.replace(changed.find(from), from.size(), to);
    write_file_atomic(cfg, changed);
    try {
      read_hci_parameters(cfg);
      return std::string();
    } catch (const Error& e) {
      return std::string(e.what());
    }
  };
  CHECK(error_with("baseline_mm = 90", "baseline_mm 90") ==
        cfg.string() + ":11: 'baseline_mm 90' is neither a [section] nor a key = value line");
  CHECK(error_with("baseline_mm = 90", "") == cfg.string() + ": [extrinsics] has no baseline_mm");
  CHECK(error_with("focus_distance_m = 8", "focus_distance_m = far") ==
        cfg.string() + ":12: [extrinsics] focus_distance_m: 'far' is not a number");
  CHECK(error_with("focal_length_mm = 100", "focal_length_mm = -1") ==
        cfg.string() + ": [intrinsics] focal_length_mm must be positive");
  CHECK(error_with("num_cams_x = 3", "num_cams_x = 1").find("num_cams_x: '1' is out of range") !=
        std::string::npos);
  CHECK(error_with("[meta]", "[other]") ==
        cfg.string() + ": no section [meta] (needed for disp_min)");

  // Views of another size than the parameters say.
  write_file_atomic(cfg, text);
  const HciParameters p = read_hci_parameters(cfg);
  HciParameters wrong = p;
  wrong.resolution_x = 512;
  ImportOptions base;
  base.folder = hci.folder;
  base.encoding = ImportEncoding::kRaw;
  const ImportScan scan = scan_folder(hci_import_options(p, base));
  DatasetSpec spec = import_spec(scan, read_view(scan.views[0]));
  const std::string expected = "the views are 16x12 px, " + cfg.string() + " says 512x12";
  CHECK_THROWS_WITH_AS(add_hci_provenance(spec, wrong, {}), expected.c_str(), Error);
}

}  // namespace
}  // namespace lf
