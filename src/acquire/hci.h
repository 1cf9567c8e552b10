// The HCI 4D light field benchmark's folders (Honauer et al., ACCV 2016): views input_Cam000.png
// ... numbered row by row from the top-left view as the viewer sees it, a parameters.cfg (INI)
// holding the rendering cameras' intrinsics and the grid, and optionally ground-truth disparity and
// depth maps as PFM files.
//
// The benchmark's views are rendered with shifted sensors so that the focus plane has zero
// disparity: every view's pixel (x, y) sees the same point of that plane. That is the light slab's
// sheared view of its focal plane (docs/geometry.md), so the geometry follows directly, in metres:
// camera spacing = baseline_mm / 1000, focal distance D = focus_distance_m, and the pixel pitch on
// the focal plane = sensor_size_mm / max(resolution) x focus_distance_m / focal_length_mm (the
// sensor size spans the larger side, as in the benchmark's toolkit). docs/dataset-format.md,
// "Importing the HCI benchmark", has the details.
#pragma once

#include <filesystem>
#include <optional>
#include <vector>

#include "acquire/import.h"
#include "codec/pfm.h"

namespace lf {

inline constexpr const char* kHciPattern = "input_Cam{index}.png";
inline constexpr const char* kHciParameters = "parameters.cfg";

struct HciParameters {
  std::filesystem::path file;
  double focal_length_mm = 0;
  double sensor_size_mm = 0;
  int resolution_x = 0, resolution_y = 0;
  int cameras_x = 0, cameras_y = 0;
  double baseline_mm = 0;
  double focus_distance_m = 0;
  double disparity_min = 0, disparity_max = 0;  // [meta] disp_min, disp_max, in pixels

  // The focal plane's pixel pitch in metres.
  double pixel_pitch_m() const;
};

// True if the folder has the benchmark's parameters.cfg and input_Cam000.png.
bool is_hci_folder(const std::filesystem::path& folder);

// Throws lf::Error naming the file (and the line) for a malformed line, a missing key or a value
// out of range.
HciParameters read_hci_parameters(const std::filesystem::path& file);

// Import options for the folder: the pattern, the grid, the orientation (rows down, columns
// right: index 0 is the top-left view) and the geometry from the parameters over `base`'s storage
// settings; other files of the folder (parameters.cfg, ground truth, masks) are skipped.
ImportOptions hci_import_options(const HciParameters& parameters, ImportOptions base);

// A ground-truth map of the folder: gt_disp_lowres.pfm (disparity, pixels between neighbouring
// views) or gt_depth_lowres.pfm (depth, metres), as read, with its range.
struct HciGroundTruth {
  std::filesystem::path file;
  FloatImage map;
  SampleRange range;
};
// Those of the two files that are present; throws lf::Error naming a file that is not PFM.
std::vector<HciGroundTruth> read_hci_ground_truth(const std::filesystem::path& folder);

// Checks the views' size against the parameters' resolution (throws lf::Error naming both) and
// records the parameters, the disparity range, the ground truth's ranges and the geometry's
// derivation in the spec's provenance.
void add_hci_provenance(DatasetSpec& spec, const HciParameters& parameters,
                        const std::vector<HciGroundTruth>& ground_truth);

}  // namespace lf
