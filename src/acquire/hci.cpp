#include "acquire/hci.h"

#include <algorithm>

#include "common/error.h"
#include "common/ini_file.h"

namespace lf {

namespace fs = std::filesystem;

double HciParameters::pixel_pitch_m() const {
  return sensor_size_mm / std::max(resolution_x, resolution_y) * focus_distance_m / focal_length_mm;
}

bool is_hci_folder(const fs::path& folder) {
  std::error_code ec;
  return fs::is_regular_file(folder / kHciParameters, ec) &&
         fs::is_regular_file(folder / "input_Cam000.png", ec);
}

HciParameters read_hci_parameters(const fs::path& file) {
  const IniFile ini = IniFile::read(file);
  const auto positive = [&](const std::string& section, const std::string& key) {
    const double v = ini.number(section, key);
    if (!(v > 0)) throw Error(file.string() + ": [" + section + "] " + key + " must be positive");
    return v;
  };
  HciParameters p;
  p.file = file;
  p.focal_length_mm = positive("intrinsics", "focal_length_mm");
  p.sensor_size_mm = positive("intrinsics", "sensor_size_mm");
  p.resolution_x = static_cast<int>(ini.integer("intrinsics", "image_resolution_x_px", 2, 16384));
  p.resolution_y = static_cast<int>(ini.integer("intrinsics", "image_resolution_y_px", 2, 16384));
  p.cameras_x = static_cast<int>(ini.integer("extrinsics", "num_cams_x", 2, 4096));
  p.cameras_y = static_cast<int>(ini.integer("extrinsics", "num_cams_y", 2, 4096));
  p.baseline_mm = positive("extrinsics", "baseline_mm");
  p.focus_distance_m = positive("extrinsics", "focus_distance_m");
  p.disparity_min = ini.number("meta", "disp_min");
  p.disparity_max = ini.number("meta", "disp_max");
  return p;
}

ImportOptions hci_import_options(const HciParameters& parameters, ImportOptions base) {
  ImportOptions& o = base;
  o.pattern = kHciPattern;
  o.grid = Size2{parameters.cameras_x, parameters.cameras_y};
  o.rows_go = RowsGo::kDown;
  o.cols_go = ColsGo::kRight;
  o.skip_unmatched = true;
  o.camera_spacing = parameters.baseline_mm / 1000.0;
  o.focal_distance = parameters.focus_distance_m;
  o.fov_degrees.reset();
  o.pixel_pitch = parameters.pixel_pitch_m();
  return o;
}

std::vector<HciGroundTruth> read_hci_ground_truth(const fs::path& folder) {
  std::vector<HciGroundTruth> found;
  for (const char* name : {"gt_disp_lowres.pfm", "gt_depth_lowres.pfm"}) {
    const fs::path file = folder / name;
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) continue;
    HciGroundTruth gt;
    gt.file = file;
    gt.map = read_pfm_file(file);
    gt.range = sample_range(gt.map);
    found.push_back(std::move(gt));
  }
  return found;
}

void add_hci_provenance(DatasetSpec& spec, const HciParameters& p,
                        const std::vector<HciGroundTruth>& ground_truth) {
  const SlabGeometry& g = spec.geometry;
  if (g.image_width != p.resolution_x || g.image_height != p.resolution_y) {
    throw Error("the views are " + std::to_string(g.image_width) + "x" +
                std::to_string(g.image_height) + " px, " + p.file.string() + " says " +
                std::to_string(p.resolution_x) + "x" + std::to_string(p.resolution_y));
  }
  nlohmann::json maps = nlohmann::json::array();
  for (const HciGroundTruth& gt : ground_truth) {
    maps.push_back({{"file", gt.file.filename().string()},
                    {"size", {gt.map.width, gt.map.height}},
                    {"range", {gt.range.min, gt.range.max}},
                    {"non_finite", gt.range.non_finite}});
  }
  spec.provenance["hci"] = {{"parameters", fs::absolute(p.file).lexically_normal().string()},
                            {"focal_length_mm", p.focal_length_mm},
                            {"sensor_size_mm", p.sensor_size_mm},
                            {"resolution", {p.resolution_x, p.resolution_y}},
                            {"cameras", {p.cameras_x, p.cameras_y}},
                            {"baseline_mm", p.baseline_mm},
                            {"focus_distance_m", p.focus_distance_m},
                            {"disparity_range", {p.disparity_min, p.disparity_max}},
                            {"ground_truth", maps}};
  spec.provenance["geometry_choices"] = {
      {"units", "metres"},
      {"camera_spacing", "baseline_mm / 1000"},
      {"focal_distance", "focus_distance_m"},
      {"pixel_pitch", "sensor_size_mm / max(resolution) x focus_distance_m / focal_length_mm"},
      {"fov_degrees", spec.provenance["geometry_choices"]["fov_degrees"]}};
}

}  // namespace lf
