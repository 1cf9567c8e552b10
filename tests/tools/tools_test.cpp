// The command-line programs, run as a user runs them.
#include <signal.h>

#include <chrono>
#include <cstdio>

#include "codec/image_file.h"
#include "common/file_io.h"
#include "common/process.h"
#include "dataset/dataset.h"
#include "dataset/decoded.h"
#include "testing/testing.h"

namespace lf {
namespace {

namespace fs = std::filesystem;

std::string quote(const fs::path& p) {
  return "'" + p.string() + "'";
}

TEST_CASE("lfgen synth builds a dataset and lfrender renders it with its ground truth") {
  testing::TempDir dir;
  const auto gen = testing::run_command(testing::program("lfgen") +
                                        " synth --quiet --cameras 5x4 --size 48 --primitives 30 "
                                        "--samples 1 --tile-size 16 --output " +
                                        quote(dir / "ds"));
  REQUIRE_MESSAGE(gen.exit_code == 0, gen.output);
  const Dataset d = Dataset::open(dir / "ds");
  CHECK(d.geometry().cameras_u == 5);
  CHECK(d.geometry().cameras_v == 4);
  CHECK(d.geometry().image_width == 48);
  CHECK(d.tile_grid().count() == 9);
  CHECK(d.spec().provenance["scene"]["primitives"] == 30);
  CHECK(d.has_depth());  // the ray tracer's exact depth, by default
  // The scene's depths, from the ray tracer: around the focal plane z = -4, the backdrop behind.
  REQUIRE(d.spec().focus.has_value());
  CHECK(d.spec().focus->nearest > 2);
  CHECK(d.spec().focus->nearest < 4);
  CHECK(d.spec().focus->farthest > 4);
  CHECK(d.spec().focus->recommended_depth ==
        doctest::Approx(2 / (1 / d.spec().focus->nearest + 1 / d.spec().focus->farthest)));

  const auto out = testing::run_command(
      testing::program("lfrender") + " --dataset " + quote(dir / "ds") +
      " --view 0.3,-0.2,4 --size 40x30 --scheme quadrilinear --output " + quote(dir / "view.png") +
      " --ground-truth " + quote(dir / "truth.png") + " --diff " + quote(dir / "diff.png"));
  REQUIRE_MESSAGE(out.exit_code == 0, out.output);
  CHECK(out.output.find("PSNR") != std::string::npos);
  CHECK(out.output.find("footprint:") != std::string::npos);
  for (const char* name : {"view.png", "truth.png", "diff.png"}) {
    const Image image = read_image_file(dir / name);
    CHECK(image.width == 40);
    CHECK(image.height == 30);
  }

  // The depth-corrected scheme through the ray tracer's depth maps: its footprint over the maps'
  // disparity range, and closer to the ground truth than quadrilinear.
  const auto psnr_of = [](const std::string& output) {
    const std::size_t at = output.find("PSNR ");
    REQUIRE(at != std::string::npos);
    return std::stod(output.substr(at + 5));
  };
  const auto corrected = testing::run_command(
      testing::program("lfrender") + " --dataset " + quote(dir / "ds") +
      " --view 0.3,-0.2,4 --size 40x30 --scheme depth-corrected --output " +
      quote(dir / "corrected.png") + " --ground-truth " + quote(dir / "truth.png"));
  REQUIRE_MESSAGE(corrected.exit_code == 0, corrected.output);
  CHECK(corrected.output.find("scheme=depth-corrected") != std::string::npos);
  CHECK(corrected.output.find(" tiles=") != std::string::npos);
  CHECK(corrected.output.find("(and as many depth tiles)") != std::string::npos);
  CHECK(psnr_of(corrected.output) > psnr_of(out.output));

  // Other focal planes: each named on the result line, auto-focus's time in the log.
  const auto focused = [&](const std::string& focus) {
    return testing::run_command(testing::program("lfrender") + " --dataset " + quote(dir / "ds") +
                                " --view 0.3,-0.2,4 --size 40x30 --focus " + focus + " --output " +
                                quote(dir / "focused.png"));
  };
  const auto plane = focused("plane");
  REQUIRE_MESSAGE(plane.exit_code == 0, plane.output);
  CHECK(plane.output.find("focal_disparity=0\n") != std::string::npos);
  const auto recommended = focused("recommended");
  REQUIRE_MESSAGE(recommended.exit_code == 0, recommended.output);
  CHECK(recommended.output.find("focal plane: disparity") != std::string::npos);
  const auto automatic = focused("auto");
  REQUIRE_MESSAGE(automatic.exit_code == 0, automatic.output);
  CHECK(automatic.output.find("auto-focus:") != std::string::npos);
  const auto by_depth = focused("depth=8");
  REQUIRE_MESSAGE(by_depth.exit_code == 0, by_depth.output);
  CHECK(by_depth.output.find("depth 8") != std::string::npos);
  const auto bad = focused("depth=0");
  CHECK(bad.exit_code == 2);
  CHECK(bad.output.find("camera plane") != std::string::npos);
  CHECK(focused("sharp").exit_code == 2);
  CHECK(focused("disparity=1e9").exit_code == 1);  // beyond what a view may ask
}

TEST_CASE("bad flags and bad input give clear errors and non-zero exit codes") {
  testing::TempDir dir;
  const std::string lfgen = testing::program("lfgen"), lfrender = testing::program("lfrender");
  auto r = testing::run_command(lfgen + " synth --output " + quote(dir / "x") + " --bogus");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("bogus") != std::string::npos);
  r = testing::run_command(lfgen + " synth");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("output") != std::string::npos);
  r = testing::run_command(lfgen + " synth --cameras 1x4 --output " + quote(dir / "x"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("camera grid 1x4") != std::string::npos);
  r = testing::run_command(lfgen + " frobnicate");
  CHECK(r.exit_code == 2);
  r = testing::run_command(lfrender + " --dataset " + quote(dir / "missing"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("does not exist") != std::string::npos);
  r = testing::run_command(
      lfgen + " synth --quiet --cameras 2x2 --size 8 --tile-size 0 --samples 1 --output " +
      quote(dir / "ds"));
  REQUIRE(r.exit_code == 0);
  r = testing::run_command(lfrender + " --dataset " + quote(dir / "ds") + " --view nan,0,4");
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("not finite") != std::string::npos);
  r = testing::run_command(lfrender + " --dataset " + quote(dir / "ds") + " --eye 0,0,-9");
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("not in front of the focal plane") != std::string::npos);
  r = testing::run_command(lfrender + " --dataset " + quote(dir / "ds") + " --scheme bicubic");
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("unknown scheme") != std::string::npos);
  r = testing::run_command(lfgen + " synth --quiet --cameras 2x2 --size 8 --output " +
                           quote(dir / "ds"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("already exists") != std::string::npos);
  const auto help = testing::run_command(lfgen + " synth --help");
  CHECK(help.exit_code == 0);
  CHECK(help.output.find("--no-depth") != std::string::npos);
  r = testing::run_command(lfgen + " synth --cameras 2x2 --size 8 --no-depth --output " +
                           quote(dir / "flat"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  CHECK(r.output.find("no depth maps") != std::string::npos);  // the summary line
  CHECK_FALSE(Dataset::open(dir / "flat").has_depth());
  CHECK_FALSE(fs::exists(dir / "flat" / kDepthPackFile));
  r = testing::run_command(lfrender + " --dataset " + quote(dir / "flat") +
                           " --scheme depth-corrected --output " + quote(dir / "flat.png"));
  CHECK(r.exit_code != 0);
  CHECK(r.output.find("has no depth maps, which the depth-corrected scheme needs (lfgen depth") !=
        std::string::npos);
  CHECK(testing::run_command(lfrender + " --help").exit_code == 0);
}

TEST_CASE(
    "lfgen import builds a dataset from a folder of camera images, with clear errors for bad "
    "input") {
  testing::TempDir dir;
  fs::create_directories(dir / "views");
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) {
      const std::string name = "v" + std::to_string(r) + "_" + std::to_string(c) + "_" +
                               std::to_string(-4 * r) + ".1_" + std::to_string(4 * c) + ".0.jpg";
      write_image_file(dir / "views" / name,
                       testing::smooth_image(24, 16, static_cast<std::uint64_t>(3 * r + c)), 90);
    }
  }
  const std::string lfgen = testing::program("lfgen");
  const std::string input = " --input " + quote(dir / "views");
  auto r = testing::run_command(lfgen + " import --quiet" + input +
                                " --pattern 'v{row}_{col}_{y}_{x}.jpg' --rows-go up " +
                                "--cols-go left --output " + quote(dir / "ds"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  CHECK(r.output.find("grid fit: spacing 4") != std::string::npos);
  const Dataset d = Dataset::open(dir / "ds");
  CHECK(d.geometry().cameras_u == 3);
  CHECK(d.geometry().cameras_v == 2);
  CHECK(d.spec().provenance["source"]["cols_go"] == "left");
  CHECK(d.spec().provenance.contains("grid_fit"));
  CHECK(d.spec().provenance["command"].get<std::string>().find("lfgen import") !=
        std::string::npos);

  // The same from a config file, with a flag overriding it.
  write_file_atomic(dir / "import.json",
                    std::string(R"({"pattern": "v{row}_{col}_{y}_{x}.jpg", "encoding": "raw"})"));
  r = testing::run_command(lfgen + " import --quiet" + input + " --config " +
                           quote(dir / "import.json") + " --tile-size 8 --output " +
                           quote(dir / "raw"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  CHECK(Dataset::open(dir / "raw").spec().tile_size == 8);

  r = testing::run_command(lfgen + " import" + input + " --output " + quote(dir / "x"));
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("pattern is needed") != std::string::npos);
  r = testing::run_command(lfgen + " import --input " + quote(dir / "none") +
                           " --pattern 'a{row}{col}' --output " + quote(dir / "x"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("does not exist") != std::string::npos);
  write_file_atomic(dir / "bad.json", std::string(R"({"rows": "up"})"));
  r = testing::run_command(lfgen + " import" + input + " --config " + quote(dir / "bad.json") +
                           " --output " + quote(dir / "x"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("bad.json: 'rows': unknown setting") != std::string::npos);
  r = testing::run_command(lfgen + " import" + input +
                           " --pattern 'v{row}_{col}_{y}_{x}.jpg' --rows-go sideways --output " +
                           quote(dir / "x"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("not a row direction") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "x"));
  CHECK(testing::run_command(lfgen + " import --help").exit_code == 0);
}

TEST_CASE("lfgen import reads numbered folders with --grid and detects the HCI benchmark layout") {
  testing::TempDir dir;
  fs::create_directories(dir / "numbered");
  for (int i = 0; i < 6; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "input_Cam%03d.png", i);
    write_image_file(dir / "numbered" / name,
                     testing::smooth_image(16, 12, static_cast<std::uint64_t>(i)));
  }
  const std::string lfgen = testing::program("lfgen");
  const std::string input = " --input " + quote(dir / "numbered");
  auto r = testing::run_command(lfgen + " import --quiet" + input +
                                " --pattern 'input_Cam{index}.png' --grid 3x2 --camera-spacing 1 "
                                "--encoding raw --output " +
                                quote(dir / "ds"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  CHECK(Dataset::open(dir / "ds").geometry().cameras_u == 3);
  r = testing::run_command(lfgen + " import" + input +
                           " --pattern 'input_Cam{index}.png' --output " + quote(dir / "x"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("give the grid's shape (--grid COLSxROWS)") != std::string::npos);

  write_file_atomic(dir / "numbered" / "parameters.cfg",
                    std::string("[intrinsics]\nfocal_length_mm = 100\nimage_resolution_x_px = 16\n"
                                "image_resolution_y_px = 12\nsensor_size_mm = 35\n"
                                "[extrinsics]\nnum_cams_x = 3\nnum_cams_y = 2\nbaseline_mm = 90\n"
                                "focus_distance_m = 8\n[meta]\ndisp_min = -1.5\ndisp_max = 1.5\n"));
  r = testing::run_command(lfgen + " import --quiet" + input + " --output " + quote(dir / "hci"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  CHECK(r.output.find("importing it as the HCI benchmark") != std::string::npos);
  CHECK(r.output.find("HCI disparity range -1.5..1.5 px") != std::string::npos);
  const Dataset hci = Dataset::open(dir / "hci");
  CHECK(hci.geometry().focal_distance == 8);
  CHECK(hci.geometry().camera_spacing_u == doctest::Approx(0.09));
  CHECK(hci.spec().encoding == Encoding::kRaw);
  CHECK(hci.spec().provenance["hci"]["disparity_range"][1] == 1.5);
  r = testing::run_command(lfgen + " import --layout hci --grid 9x9" + input + " --output " +
                           quote(dir / "x"));
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--grid does not go with --layout hci") != std::string::npos);
  write_file_atomic(dir / "import.json", std::string(R"({"camera_spacing": 2})"));
  r = testing::run_command(lfgen + " import --layout hci --config " + quote(dir / "import.json") +
                           input + " --output " + quote(dir / "x"));
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("the config's \"camera_spacing\" does not go with --layout hci") !=
        std::string::npos);
  CHECK_FALSE(fs::exists(dir / "x"));
}

TEST_CASE("lfrender --camera renders exactly the camera's stored image, and checks j,k") {
  testing::TempDir dir;
  const std::string lfrender = testing::program("lfrender");
  REQUIRE(testing::run_command(testing::program("lfgen") +
                               " synth --quiet --cameras 4x3 --size 24 --primitives 20 "
                               "--samples 1 --tile-size 8 --output " +
                               quote(dir / "ds"))
              .exit_code == 0);
  const Dataset d = Dataset::open(dir / "ds");
  const DecodedLightField stored = decode_all(d, 2);
  for (const char* scheme : {"nearest", "uv-bilinear", "quadrilinear"}) {
    CAPTURE(scheme);
    const auto r = testing::run_command(
        lfrender + " --dataset " + quote(dir / "ds") + " --camera 2,1 --scheme " + scheme +
        " --output " + quote(dir / "cam.png") + " --ground-truth " + quote(dir / "truth.png"));
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    CHECK(r.output.find("camera=2,1") != std::string::npos);
    CHECK(r.output.find("against camera (2, 1)'s stored image: PSNR inf dB") != std::string::npos);
    CHECK(r.output.find("against the ground truth: PSNR") != std::string::npos);
    // The stored JPEG's decoded pixels exactly: what the renderer itself reads.
    CHECK(read_image_file(dir / "cam.png").pixels ==
          stored.images[static_cast<std::size_t>(d.geometry().camera_index(2, 1))].pixels);
    CHECK(read_image_file(dir / "truth.png").width == 24);
  }
  auto r = testing::run_command(lfrender + " --dataset " + quote(dir / "ds") + " --camera 4,0");
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("--camera 4,0: j must be in 0..3 (the dataset has 4x3 cameras)") !=
        std::string::npos);
  r = testing::run_command(lfrender + " --dataset " + quote(dir / "ds") + " --camera 0,-1");
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("k must be in 0..2") != std::string::npos);
  r = testing::run_command(lfrender + " --dataset " + quote(dir / "ds") + " --camera 1");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--camera takes j,k") != std::string::npos);
  r = testing::run_command(lfrender + " --dataset " + quote(dir / "ds") +
                           " --camera 1,1 --eye 0,0,4");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--eye does not go with --camera") != std::string::npos);
  r = testing::run_command(lfrender + " --dataset " + quote(dir / "ds") +
                           " --camera 1,1 --up 1,0,0");
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--up does not go with --camera") != std::string::npos);
}

TEST_CASE("an interrupted generation leaves nothing that looks like a dataset") {
  testing::TempDir dir, logs;
  const std::string out = (dir / "ds").string();
  ChildProcess lfgen({testing::program("lfgen"), "synth", "--quiet", "--cameras", "16x16", "--size",
                      "256", "--samples", "2", "--output", out},
                     logs / "lfgen.log");
  // Interrupted once the generation is under way: its staging directory has appeared.
  REQUIRE_MESSAGE(testing::wait_until([&] { return !fs::is_empty(dir.path()) || !lfgen.running(); },
                                      std::chrono::seconds(60)),
                  "lfgen staged nothing within 60 s:\n"
                      << lfgen.log());
  const bool succeeded = lfgen.stop(SIGINT, 60) == 0;
  CHECK_FALSE(succeeded);
  CHECK_FALSE(fs::exists(dir / "ds"));
  CHECK(fs::is_empty(dir.path()));  // the staging directory was removed too
}

TEST_CASE("lfgen split writes parts holding the whole's stored tiles, and refuses bad splits") {
  testing::TempDir dir;
  const std::string lfgen = testing::program("lfgen");
  REQUIRE(testing::run_command(lfgen +
                               " synth --quiet --cameras 5x4 --size 32 --samples 1 --tile-size 16 "
                               "--output " +
                               quote(dir / "ds"))
              .exit_code == 0);
  const Dataset whole = Dataset::open(dir / "ds");
  for (const int parts : {2, 3}) {
    CAPTURE(parts);
    const auto r =
        testing::run_command(lfgen + " split " + quote(dir / "ds") + " --parts " +
                             std::to_string(parts) + " --output " + quote(dir / "parts"));
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    CHECK(r.output.find("lfgen split: 100%") != std::string::npos);
    CHECK(r.output.find("depth maps") != std::string::npos);  // the summary line
    int next = 0;
    for (int i = 1; i <= parts; ++i) {
      const Dataset part = Dataset::open(
          dir / "parts" / ("ds.part-" + std::to_string(i) + "-of-" + std::to_string(parts)));
      CHECK(part.part() == split_range(whole.geometry(), parts, i));
      CHECK(part.part().first == next);
      CHECK(part.part().first % 5 == 0);  // whole rows: 2 and 3 parts of 4 rows
      next = part.part().end;
      CHECK(part.version() == whole.version());
      for (int c = part.part().first; c < part.part().end; ++c) {
        for (int t = 0; t < whole.tile_grid().count(); ++t) {
          const auto a = part.tile_bytes(c, t), b = whole.tile_bytes(c, t);
          CHECK(std::equal(a.begin(), a.end(), b.begin(), b.end()));
          CHECK(part.tile_crc(c, t) == whole.tile_crc(c, t));
          const auto da = part.depth_tile_bytes(c, t), db = whole.depth_tile_bytes(c, t);
          CHECK(std::equal(da.begin(), da.end(), db.begin(), db.end()));
        }
      }
    }
    CHECK(next == 20);
  }
  // One part only; existing parts refused before anything is written, replaced with --force.
  auto r = testing::run_command(lfgen + " split --quiet " + quote(dir / "ds") +
                                " --parts 7 --part 4 --output " + quote(dir / "one"));
  REQUIRE_MESSAGE(r.exit_code == 0, r.output);
  CHECK(fs::exists(dir / "one" / "ds.part-4-of-7"));
  CHECK(std::distance(fs::directory_iterator(dir / "one"), fs::directory_iterator()) == 1);
  r = testing::run_command(lfgen + " split --quiet " + quote(dir / "ds") + " --parts 2 --output " +
                           quote(dir / "parts"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("ds.part-1-of-2 already exists") != std::string::npos);
  r = testing::run_command(lfgen + " split --quiet --force " + quote(dir / "ds") +
                           " --parts 2 --output " + quote(dir / "parts"));
  CHECK(r.exit_code == 0);
  r = testing::run_command(lfgen + " split " + quote(dir / "ds") + " --parts 1 --output " +
                           quote(dir / "x"));
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--parts must be 2..20") != std::string::npos);
  r = testing::run_command(lfgen + " split " + quote(dir / "ds") + " --parts 21 --output " +
                           quote(dir / "x"));
  CHECK(r.exit_code == 2);
  r = testing::run_command(lfgen + " split " + quote(dir / "ds") + " --parts 3 --part 4 --output " +
                           quote(dir / "x"));
  CHECK(r.exit_code == 2);
  CHECK(r.output.find("--part must be 1..3") != std::string::npos);
  r = testing::run_command(lfgen + " split " + quote(dir / "parts" / "ds.part-1-of-2") +
                           " --parts 2 --output " + quote(dir / "x"));
  CHECK(r.exit_code == 1);
  CHECK(r.output.find("is already a part") != std::string::npos);
  CHECK(testing::run_command(lfgen + " split --help").exit_code == 0);
}

}  // namespace
}  // namespace lf
