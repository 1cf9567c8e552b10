// Real light fields: a folder of camera-array or gantry images (PNG or JPEG) on a regular grid,
// their file names mapped to grid positions by a pattern (acquire/file_pattern.h), turned into a
// dataset. Recorded camera positions in the names are fitted with a regular grid
// (acquire/grid_fit.h), and the fit, the folder and the pattern go into the manifest's provenance.
//
// Orientation: camera (j, k) of a dataset has j increasing along +x (u) and k along +y (v), k = 0
// the bottom row. Folders number rows and columns their own way; `rows_go` and `cols_go` say which
// way in the world increasing row and column numbers go (for the Stanford archive: rows up,
// columns left; docs/results.md shows how that was read off the images' parallax). A folder whose
// names carry one number per view ({index}) numbers them row by row: with `grid` C x R, index
// first + r C + c is row r, column c, where first is the smallest index found; with the default
// directions, row 0 is the top row and column 0 the left one, so the first index is the top-left
// view as seen by the viewer (as in the HCI benchmark).
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "acquire/file_pattern.h"
#include "acquire/grid_fit.h"
#include "codec/jpeg.h"
#include "common/image.h"
#include "common/parse.h"
#include "common/progress.h"
#include "dataset/dataset.h"

namespace lf {

enum class RowsGo { kDown, kUp };
enum class ColsGo { kRight, kLeft };
RowsGo parse_rows_go(const std::string& text);  // "down" or "up"
ColsGo parse_cols_go(const std::string& text);  // "right" or "left"
std::string to_string(RowsGo r);
std::string to_string(ColsGo c);

// How the images are stored: the source JPEG files byte for byte (no second lossy encoding;
// untiled), or decoded and encoded again as JPEG or raw.
enum class ImportEncoding { kKeep, kJpeg, kRaw };
ImportEncoding parse_import_encoding(const std::string& text);  // "keep", "jpeg" or "raw"
std::string to_string(ImportEncoding e);

struct ImportOptions {
  std::filesystem::path folder;
  std::string pattern;
  std::optional<Size2> grid;  // columns x rows: needed with, and only with, an {index} pattern
  RowsGo rows_go = RowsGo::kDown;
  ColsGo cols_go = ColsGo::kRight;
  // Geometry, in world units. Camera spacing: given, or the grid fit's (in the recorded
  // positions' units). Focal distance D: given, or 4 x the grid's half extent. Horizontal field
  // of view of an image (degrees, which sets the pixel pitch as 2 D tan(fov/2) / S): given, or the
  // one that makes the focal rectangle as wide as the camera grid (28.1 degrees with the default
  // D): the proportions of the synthetic datasets. Pixels are square.
  std::optional<double> camera_spacing;
  std::optional<double> focal_distance;
  std::optional<double> fov_degrees;
  std::optional<double> pixel_pitch;  // on the focal plane; overrides fov_degrees (HCI import)
  ImportEncoding encoding = ImportEncoding::kKeep;
  int jpeg_quality = 95;
  ChromaSubsampling subsampling = ChromaSubsampling::k444;
  std::optional<int> tile_size;  // default: 0 (whole images) when keeping, 64 when encoding
  Rgb8 background{0, 0, 0};
  bool skip_unmatched = false;  // ignore (and report) files that do not match the pattern
};

// Reads a config file's settings over `base`: a JSON object with any of "pattern", "grid"
// ("COLSxROWS"), "rows_go",
// "cols_go", "camera_spacing", "focal_distance", "fov_degrees", "encoding", "quality",
// "subsampling", "tile_size", "background" ("r,g,b"), "skip_unmatched". Unknown keys are errors.
ImportOptions import_options_from_json(const nlohmann::json& config, ImportOptions base);

struct ImportedView {
  std::filesystem::path file;
  int row = 0, col = 0;                // as named, or from the index
  std::optional<int> index;            // as named, with an {index} pattern
  int j = 0, k = 0;                    // in the dataset
  std::optional<PlanePoint> recorded;  // the position in the name, if the pattern has one
};

// A folder scanned: every view found and placed, the grid complete, the positions fitted.
struct ImportScan {
  ImportOptions options;
  int cameras_u = 0, cameras_v = 0;
  int first_row = 0, first_col = 0;            // the smallest row and column numbers
  std::optional<int> first_index;              // with an {index} pattern: the smallest index
  std::vector<ImportedView> views;             // by camera index k U + j
  std::vector<std::filesystem::path> skipped;  // files that did not match (with skip_unmatched)
  std::optional<GridFit> fit;  // in the recorded positions' units and grid indices (j, k)
};

// Throws lf::Error naming the folder or file: a missing or empty folder, a name that does not
// match the pattern, two files for one grid position, a grid with holes (with {index}: which
// indices are missing) or fewer than 2 x 2 views, an {index} pattern without a grid shape or an
// index beyond it, a grid shape with a {row} and {col} pattern.
ImportScan scan_folder(const ImportOptions& options);

// One view's file: its bytes and decoded pixels. Throws lf::Error naming the file when it cannot
// be read or is not a PNG or JPEG image.
struct ViewFile {
  std::vector<std::uint8_t> bytes;
  Image image;
};
ViewFile read_view(const ImportedView& view);

// Every view decoded, by camera index, `threads` at a time; throws lf::Error naming the first
// file (in camera order) whose size differs from the first view's.
std::vector<Image> read_views(const ImportScan& scan, int threads, Progress* progress = nullptr);

// The dataset a scan becomes: geometry (see ImportOptions), encoding, and a provenance recording
// the folder, the pattern, the orientation, the fit, the recorded positions of every camera in
// world coordinates, and the geometry's choices. `first` is any view's decoded image (its size is
// the dataset's). Throws lf::Error when a choice is impossible (no spacing given nor fitted).
DatasetSpec import_spec(const ImportScan& scan, const ViewFile& first);

// Writes the dataset: every view read (and checked: size, and for kKeep a JPEG with the first
// view's chroma subsampling) and stored, `threads` at a time, atomically at `directory`. `stop`
// (if set) is polled between views; when it returns true the work is abandoned with an lf::Error
// and nothing appears at `directory`.
// Where the imported scene lies, estimated from the four views around the grid's centre
// (render/focus.h's estimate_scene_focus); nothing when no plane is found in front of the cameras.
std::optional<SceneFocus> estimate_imported_focus(const ImportScan& scan,
                                                  const SlabGeometry& geometry);

void write_imported_dataset(const ImportScan& scan, const DatasetSpec& spec,
                            const std::filesystem::path& directory, bool replace, int threads,
                            Progress* progress = nullptr, const std::function<bool()>& stop = {});

}  // namespace lf
