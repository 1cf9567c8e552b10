// lfgen import: a folder of real camera images into a dataset (acquire/import.h), with the grid
// geometry from the command line and/or a small JSON config, or from the HCI benchmark's
// parameters.cfg (acquire/hci.h); the grid fit reported, a progress line and a clean stop on
// SIGINT/SIGTERM.
#include <spdlog/spdlog.h>

#include <iostream>
#include <optional>

#include "acquire/hci.h"
#include "acquire/import.h"
#include "cli/cli.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/parallel.h"
#include "common/parse.h"
#include "lfgen/commands.h"

namespace lf::lfgen {

namespace po = boost::program_options;

int import(int argc, const char* const* argv) {
  return cli::run("lfgen import", [&] {
    po::options_description options(
        "lfgen import [options] --input DIR --output DIR\n\n"
        "Builds a dataset from a folder of camera-array or gantry images (PNG or JPEG) on a\n"
        "regular grid. File names give each view's row and column, and optionally the camera's\n"
        "recorded position, through a pattern such as out_{row}_{col}_{y}_{x}.jpg. Recorded\n"
        "positions are fitted with a regular grid and the residual reported. Settings may come\n"
        "from --config (a JSON object, e.g. configs/import/stanford-lego-knights.json); flags\n"
        "override it.\n\n"
        "Numbered folders: a pattern with {index} instead of {row} and {col} (view_{index}.png)\n"
        "numbers the views row by row from the smallest index found, over the grid --grid\n"
        "COLSxROWS: index first + r*COLS + c is row r, column c. With the default --rows-go down\n"
        "and --cols-go right, row 0 is the top row and column 0 the left one, so the first index\n"
        "is the top-left view as the viewer sees it (the dataset's camera (0,0) is bottom "
        "left).\n\n"
        "The HCI 4D light field benchmark: --layout hci, or a folder holding parameters.cfg and\n"
        "input_Cam000.png when no pattern is given, imports input_Cam{index}.png with the grid\n"
        "and geometry of parameters.cfg, in metres (camera spacing = baseline, focal distance =\n"
        "focus distance; docs/dataset-format.md), stored raw unless --encoding says otherwise.\n"
        "\noptions");
    auto add = options.add_options();
    add("help,h", "show this help");
    add("input,i", po::value<std::string>()->required(), "folder of camera images");
    add("output,o", po::value<std::string>()->required(), "dataset directory to create");
    add("force", "replace the output if it exists");
    add("config", po::value<std::string>(),
        "JSON file of settings (keys as the flags, with underscores)");
    add("layout", po::value<std::string>(),
        "pattern (file names by --pattern) or hci (the HCI benchmark; default: detected)");
    add("pattern", po::value<std::string>(),
        "file name pattern: {row} and {col}, or {index}; optional {x} {y}");
    add("grid", po::value<std::string>(),
        "the grid COLSxROWS of an {index} pattern (e.g. 9x9), numbered row by row");
    add("rows-go", po::value<std::string>(),
        "which way increasing row numbers go: down (default) or up");
    add("cols-go", po::value<std::string>(),
        "which way increasing column numbers go: right (default) or left");
    add("camera-spacing", po::value<double>(),
        "distance between neighbouring cameras (default: fitted)");
    add("focal-distance", po::value<double>(),
        "distance D to the focal plane (default: 4 x the grid's half extent)");
    add("fov", po::value<double>(),
        "horizontal field of view of an image, degrees (default: the focal rectangle as wide as "
        "the grid)");
    add("encoding", po::value<std::string>(), "keep (the source JPEG files, default), jpeg or raw");
    add("quality", po::value<int>(), "JPEG quality when encoding (default 95)");
    add("subsampling", po::value<std::string>(),
        "JPEG chroma subsampling when encoding: 444 (default) or 420");
    add("tile-size", po::value<int>(), "tile size when encoding (default 64; 0: whole images)");
    add("background", po::value<std::string>(), "colour of rays outside the slab (default 0,0,0)");
    add("skip-unmatched", "ignore files whose names do not match the pattern");
    cli::add_threads_option(options, hardware_threads(), "worker threads");
    cli::add_quiet_option(options);
    cli::add_log_level_option(options);
    po::variables_map vm;
    if (!cli::parse(argc, argv, options, vm)) return 0;
    cli::setup_logging(vm);

    ImportOptions o;
    nlohmann::json config = nlohmann::json::object();
    if (vm.count("config")) {
      const std::string path = vm["config"].as<std::string>();
      try {
        config = nlohmann::json::parse(read_text_file(path));
        o = import_options_from_json(config, o);
      } catch (const nlohmann::json::exception& e) {
        throw Error(path + ": not valid JSON: " + e.what());
      } catch (const Error& e) {
        throw Error(path + ": " + e.what());
      }
    }
    o.folder = vm["input"].as<std::string>();
    const std::string layout = vm.count("layout") ? vm["layout"].as<std::string>() : "";
    if (!layout.empty() && layout != "pattern" && layout != "hci")
      throw cli::UsageError("--layout must be pattern or hci, not '" + layout + "'");
    const bool pattern_given = vm.count("pattern") > 0 || !o.pattern.empty();
    const bool hci =
        layout == "hci" || (layout.empty() && !pattern_given && is_hci_folder(o.folder));
    if (hci && layout.empty()) {
      spdlog::info("{} holds {} and input_Cam000.png: importing it as the HCI benchmark",
                   o.folder.string(), kHciParameters);
    }
    if (hci) {
      // The benchmark's own file describes the grid and the cameras; a second description could
      // only contradict it.
      for (const char* flag :
           {"pattern", "grid", "rows-go", "cols-go", "camera-spacing", "focal-distance", "fov"}) {
        if (vm.count(flag))
          throw cli::UsageError(std::string("--") + flag + " does not go with --layout hci: " +
                                kHciParameters + " describes the grid and the cameras");
      }
      for (const char* key : {"pattern", "grid", "rows_go", "cols_go", "camera_spacing",
                              "focal_distance", "fov_degrees"}) {
        if (config.contains(key))
          throw cli::UsageError(std::string("the config's \"") + key +
                                "\" does not go with --layout hci: " + kHciParameters +
                                " describes the grid and the cameras");
      }
    }
    if (vm.count("pattern")) o.pattern = vm["pattern"].as<std::string>();
    if (o.pattern.empty() && !hci)
      throw cli::UsageError(
          "a file name pattern is needed (--pattern or the config's \"pattern\")");
    if (vm.count("grid")) o.grid = parse_size(vm["grid"].as<std::string>());
    if (vm.count("rows-go")) o.rows_go = parse_rows_go(vm["rows-go"].as<std::string>());
    if (vm.count("cols-go")) o.cols_go = parse_cols_go(vm["cols-go"].as<std::string>());
    if (vm.count("camera-spacing")) o.camera_spacing = vm["camera-spacing"].as<double>();
    if (vm.count("focal-distance")) o.focal_distance = vm["focal-distance"].as<double>();
    if (vm.count("fov")) o.fov_degrees = vm["fov"].as<double>();
    // The benchmark's views are PNG, which cannot be kept as JPEG; raw keeps their pixels exactly.
    if (hci && !config.contains("encoding")) o.encoding = ImportEncoding::kRaw;
    if (vm.count("encoding")) o.encoding = parse_import_encoding(vm["encoding"].as<std::string>());
    if (vm.count("quality")) o.jpeg_quality = vm["quality"].as<int>();
    if (vm.count("subsampling"))
      o.subsampling = parse_chroma_subsampling(vm["subsampling"].as<std::string>());
    if (vm.count("tile-size")) o.tile_size = vm["tile-size"].as<int>();
    if (vm.count("background")) {
      const auto rgb = parse_rgb(vm["background"].as<std::string>());
      o.background = {rgb[0], rgb[1], rgb[2]};
    }
    if (vm.count("skip-unmatched")) o.skip_unmatched = true;

    std::optional<HciParameters> hci_parameters;
    std::vector<HciGroundTruth> ground_truth;
    if (hci) {
      hci_parameters = read_hci_parameters(o.folder / kHciParameters);
      o = hci_import_options(*hci_parameters, o);
      ground_truth = read_hci_ground_truth(o.folder);
    }

    const ImportScan scan = scan_folder(o);
    spdlog::info(
        "{}: {} views, {} x {} cameras (rows {}..{}, columns {}..{}), rows go {}, columns go "
        "{}{}",
        o.folder.string(), scan.views.size(), scan.cameras_u, scan.cameras_v, scan.first_row,
        scan.first_row + scan.cameras_v - 1, scan.first_col, scan.first_col + scan.cameras_u - 1,
        to_string(o.rows_go), to_string(o.cols_go),
        hci_parameters ? fmt::format("; HCI disparity range {:g}..{:g} px",
                                     hci_parameters->disparity_min, hci_parameters->disparity_max)
                       : "");
    for (const HciGroundTruth& gt : ground_truth) {
      spdlog::info(
          "ground truth {}: {}x{}, values {:.6g}..{:.6g}{}", gt.file.filename().string(),
          gt.map.width, gt.map.height, gt.range.min, gt.range.max,
          gt.range.non_finite > 0 ? fmt::format(" ({} not finite)", gt.range.non_finite) : "");
    }
    if (hci) {
      if (!scan.skipped.empty())
        spdlog::info("{} other files of the benchmark folder left aside", scan.skipped.size());
    } else {
      for (const auto& skipped : scan.skipped)
        spdlog::warn("skipped {}: does not match the pattern", skipped.string());
    }
    const ViewFile first = read_view(scan.views[0]);
    DatasetSpec spec = import_spec(scan, first);
    if (hci_parameters) add_hci_provenance(spec, *hci_parameters, ground_truth);
    if (scan.fit) {
      const GridFit& f = *scan.fit;
      spdlog::info(
          "grid fit: spacing {:.6g} x {:.6g}, angle {:.3f} deg; residual RMS {:.4g} max {:.4g} "
          "({:.4f} and "
          "{:.4f} spacings; worst {})",
          f.spacing_j, f.spacing_k, f.angle_degrees, f.rms_residual, f.max_residual,
          f.rms_residual / f.mean_spacing(), f.max_residual / f.mean_spacing(),
          scan.views[f.worst].file.filename().string());
    }
    const SlabGeometry& g = spec.geometry;
    spdlog::info(
        "geometry: spacing {:.6g} x {:.6g}, focal distance {:.6g}, pixel pitch {:.6g}, {}x{} px, "
        "{}",
        g.camera_spacing_u, g.camera_spacing_v, g.focal_distance, g.pixel_pitch_s, g.image_width,
        g.image_height,
        o.encoding == ImportEncoding::kKeep ? "source JPEG files kept"
                                            : "encoded as " + to_string(spec.encoding));
    spec.focus = estimate_imported_focus(scan, g);
    if (spec.focus) {
      spdlog::info(
          "focus: the scene lies at depths {:.6g} to {:.6g} (auto-focus over the central view), "
          "recommended focal depth {:.6g}",
          spec.focus->nearest, spec.focus->farthest, spec.focus->recommended_depth);
    } else {
      spdlog::info("focus: no plane in front of the cameras found; none recommended");
    }
    spec.provenance["created"] = cli::utc_timestamp();
    spec.provenance["command"] = "lfgen " + cli::command_line(argc, argv);

    const std::string output = vm["output"].as<std::string>();
    Progress progress("lfgen import", scan.views.size(), !cli::quiet(vm));
    cli::stop_on_signals();
    write_imported_dataset(scan, spec, output, vm.count("force") > 0, cli::threads(vm), &progress,
                           cli::interrupted);
    spdlog::info("wrote {}", output);
    return 0;
  });
}

}  // namespace lf::lfgen
