#include "acquire/import.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include "codec/image_file.h"
#include "common/error.h"
#include "common/file_io.h"
#include "common/parallel.h"
#include "common/parse.h"

namespace lf {

namespace fs = std::filesystem;

RowsGo parse_rows_go(const std::string& text) {
  if (text == "down") return RowsGo::kDown;
  if (text == "up") return RowsGo::kUp;
  throw Error("'" + text + "' is not a row direction (up or down)");
}

ColsGo parse_cols_go(const std::string& text) {
  if (text == "right") return ColsGo::kRight;
  if (text == "left") return ColsGo::kLeft;
  throw Error("'" + text + "' is not a column direction (right or left)");
}

std::string to_string(RowsGo r) {
  return r == RowsGo::kUp ? "up" : "down";
}
std::string to_string(ColsGo c) {
  return c == ColsGo::kLeft ? "left" : "right";
}

ImportEncoding parse_import_encoding(const std::string& text) {
  if (text == "keep") return ImportEncoding::kKeep;
  if (text == "jpeg" || text == "jpg") return ImportEncoding::kJpeg;
  if (text == "raw") return ImportEncoding::kRaw;
  throw Error("'" + text + "' is not an import encoding (keep, jpeg or raw)");
}

std::string to_string(ImportEncoding e) {
  return e == ImportEncoding::kKeep ? "keep" : e == ImportEncoding::kJpeg ? "jpeg" : "raw";
}

ImportOptions import_options_from_json(const nlohmann::json& config, ImportOptions o) {
  if (!config.is_object()) throw Error("an import config must be a JSON object");
  for (const auto& [key, value] : config.items()) {
    try {
      if (key == "pattern") {
        o.pattern = value.get<std::string>();
      } else if (key == "grid") {
        o.grid = parse_size(value.get<std::string>());
      } else if (key == "rows_go") {
        o.rows_go = parse_rows_go(value.get<std::string>());
      } else if (key == "cols_go") {
        o.cols_go = parse_cols_go(value.get<std::string>());
      } else if (key == "camera_spacing") {
        o.camera_spacing = value.get<double>();
      } else if (key == "focal_distance") {
        o.focal_distance = value.get<double>();
      } else if (key == "fov_degrees") {
        o.fov_degrees = value.get<double>();
      } else if (key == "encoding") {
        o.encoding = parse_import_encoding(value.get<std::string>());
      } else if (key == "quality") {
        o.jpeg_quality = value.get<int>();
      } else if (key == "subsampling") {
        o.subsampling = parse_chroma_subsampling(value.get<std::string>());
      } else if (key == "tile_size") {
        o.tile_size = value.get<int>();
      } else if (key == "background") {
        const auto rgb = parse_rgb(value.get<std::string>());
        o.background = {rgb[0], rgb[1], rgb[2]};
      } else if (key == "skip_unmatched") {
        o.skip_unmatched = value.get<bool>();
      } else {
        throw Error("unknown setting");
      }
    } catch (const nlohmann::json::exception&) {
      throw Error("'" + key + "': wrong type (" + value.dump() + ")");
    } catch (const Error& e) {
      throw Error("'" + key + "': " + e.what());
    }
  }
  return o;
}

namespace {

std::string range_text(int lo, int hi) {
  return std::to_string(lo) + ".." + std::to_string(hi);
}

// The camera (j, k) of every view from its row and column, the grid's rows r0..r1 and columns
// c0..c1; throws for two views in one place. Returns which cameras have a view.
std::vector<char> place_views(const ImportOptions& options, std::vector<ImportedView>& found,
                              int r0, int r1, int c0, int c1, ImportScan& scan) {
  const fs::path& folder = options.folder;
  scan.first_row = r0;
  scan.first_col = c0;
  scan.cameras_v = r1 - r0 + 1;
  scan.cameras_u = c1 - c0 + 1;
  if (scan.cameras_u < 2 || scan.cameras_v < 2) {
    throw Error("the images in " + folder.string() + " form a " + std::to_string(scan.cameras_v) +
                " x " + std::to_string(scan.cameras_u) + " grid (rows " + range_text(r0, r1) +
                ", columns " + range_text(c0, c1) + "); a light field needs at least 2 x 2 views");
  }
  const std::size_t count =
      static_cast<std::size_t>(scan.cameras_u) * static_cast<std::size_t>(scan.cameras_v);
  if (count > 4096u * 4096u)
    throw Error("a " + std::to_string(scan.cameras_v) + " x " + std::to_string(scan.cameras_u) +
                " grid is too large");
  scan.views.assign(count, ImportedView{});
  std::vector<char> present(count, 0);
  for (ImportedView& view : found) {
    view.j = options.cols_go == ColsGo::kRight ? view.col - c0 : c1 - view.col;
    view.k = options.rows_go == RowsGo::kUp ? view.row - r0 : r1 - view.row;
    const std::size_t index = static_cast<std::size_t>(view.k) * scan.cameras_u + view.j;
    if (present[index]) {
      throw Error(scan.views[index].file.string() + " and " + view.file.filename().string() +
                  (view.index ? " are both index " + std::to_string(*view.index)
                              : " are both row " + std::to_string(view.row) + ", column " +
                                    std::to_string(view.col)));
    }
    present[index] = 1;
    scan.views[index] = view;
  }
  return present;
}

// Rows and columns as named: the grid spans the smallest to the largest of each.
void place_by_row_and_column(const ImportOptions& options, std::vector<ImportedView>& found,
                             ImportScan& scan) {
  const auto [row_lo, row_hi] = std::minmax_element(found.begin(), found.end(),
                                                    [](auto& a, auto& b) { return a.row < b.row; });
  const auto [col_lo, col_hi] = std::minmax_element(found.begin(), found.end(),
                                                    [](auto& a, auto& b) { return a.col < b.col; });
  const int r0 = row_lo->row, r1 = row_hi->row, c0 = col_lo->col, c1 = col_hi->col;
  const std::vector<char> present = place_views(options, found, r0, r1, c0, c1, scan);
  const auto missing = static_cast<std::size_t>(std::count(present.begin(), present.end(), 0));
  if (missing > 0) {
    const std::size_t index =
        static_cast<std::size_t>(std::find(present.begin(), present.end(), 0) - present.begin());
    const int j = static_cast<int>(index % scan.cameras_u),
              k = static_cast<int>(index / scan.cameras_u);
    const int row = options.rows_go == RowsGo::kUp ? r0 + k : r1 - k;
    const int col = options.cols_go == ColsGo::kRight ? c0 + j : c1 - j;
    throw Error("folder " + options.folder.string() + " has no image for row " +
                std::to_string(row) + ", column " + std::to_string(col) + " (" +
                std::to_string(missing) + " of the grid's " + std::to_string(present.size()) +
                " views, rows " + range_text(r0, r1) + " and columns " + range_text(c0, c1) +
                ", are missing)");
  }
}

// One number per view, row by row over the given grid from the smallest number found.
void place_by_index(const ImportOptions& options, const FileNamePattern& pattern,
                    std::vector<ImportedView>& found, ImportScan& scan) {
  if (!options.grid) {
    throw Error("the pattern '" + pattern.text() +
                "' numbers views with {index}: give the grid's shape (--grid COLSxROWS)");
  }
  const int cols = options.grid->width, rows = options.grid->height;
  if (cols < 2 || rows < 2 || cols > 4096 || rows > 4096) {
    throw Error("grid " + std::to_string(cols) + "x" + std::to_string(rows) +
                ": a light field needs 2..4096 columns and rows");
  }
  const int first = std::min_element(found.begin(), found.end(), [](auto& a, auto& b) {
                      return *a.index < *b.index;
                    })->index.value();
  const long long count = static_cast<long long>(cols) * rows;
  for (ImportedView& view : found) {
    const long long offset = static_cast<long long>(*view.index) - first;
    if (offset >= count) {
      throw Error(view.file.string() + ": index " + std::to_string(*view.index) +
                  " is beyond the " + std::to_string(cols) + "x" + std::to_string(rows) +
                  " grid (its views are numbered " +
                  range_text(first, static_cast<int>(first + count - 1)) + ")");
    }
    view.row = static_cast<int>(offset / cols);
    view.col = static_cast<int>(offset % cols);
  }
  scan.first_index = first;
  const std::vector<char> present = place_views(options, found, 0, rows - 1, 0, cols - 1, scan);
  // The missing views by index, in index order, the first few named.
  std::vector<int> missing;
  for (int offset = 0; offset < count; ++offset) {
    const int row = offset / cols, col = offset % cols;
    const int j = options.cols_go == ColsGo::kRight ? col : cols - 1 - col;
    const int k = options.rows_go == RowsGo::kUp ? row : rows - 1 - row;
    if (!present[static_cast<std::size_t>(k) * cols + j]) missing.push_back(first + offset);
  }
  if (!missing.empty()) {
    constexpr std::size_t kNamed = 10;
    std::string named;
    for (std::size_t i = 0; i < std::min(missing.size(), kNamed); ++i)
      named += (i > 0 ? ", " : "") + std::to_string(missing[i]);
    if (missing.size() > kNamed) named += ", ...";
    throw Error("folder " + options.folder.string() + " has no image for " +
                (missing.size() == 1 ? "index " : "indices ") + named + " (" +
                std::to_string(missing.size()) + " of the " + std::to_string(cols) + "x" +
                std::to_string(rows) + " grid's " + std::to_string(count) + " views, numbered " +
                range_text(first, static_cast<int>(first + count - 1)) + ", are missing)");
  }
}

}  // namespace

ImportScan scan_folder(const ImportOptions& options) {
  const fs::path& folder = options.folder;
  std::error_code ec;
  if (!fs::exists(folder, ec)) throw Error("folder " + folder.string() + " does not exist");
  if (!fs::is_directory(folder, ec)) throw Error(folder.string() + " is not a folder");
  const FileNamePattern pattern(options.pattern);

  ImportScan scan;
  scan.options = options;
  std::vector<fs::path> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name[0] == '.' || !entry.is_regular_file())
      continue;  // hidden files, folders
    files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<ImportedView> found;
  for (const fs::path& file : files) {
    const auto fields = pattern.match(file.filename().string());
    if (!fields) {
      if (options.skip_unmatched) {
        scan.skipped.push_back(file);
        continue;
      }
      throw Error(file.string() + " does not match the pattern '" + pattern.text() +
                  "' (skip such files with --skip-unmatched)");
    }
    ImportedView view;
    view.file = file;
    view.row = fields->row;
    view.col = fields->col;
    if (pattern.has_index()) view.index = fields->index;
    if (pattern.has_positions()) view.recorded = PlanePoint{fields->x, fields->y};
    found.push_back(view);
  }
  if (found.empty()) {
    throw Error("folder " + folder.string() + " has no files matching the pattern '" +
                pattern.text() + "'" +
                (files.empty() ? " (it is empty)"
                               : " (the first file is " + files.front().filename().string() + ")"));
  }
  if (pattern.has_index()) {
    place_by_index(options, pattern, found, scan);
  } else {
    if (options.grid) {
      throw Error("a grid shape is for patterns with {index}; '" + pattern.text() +
                  "' names rows and columns");
    }
    place_by_row_and_column(options, found, scan);
  }
  if (pattern.has_positions()) {
    std::vector<GridSample> samples;
    samples.reserve(scan.views.size());
    for (const ImportedView& view : scan.views) samples.push_back({view.j, view.k, *view.recorded});
    try {
      scan.fit = fit_regular_grid(samples);
    } catch (const Error& e) {
      throw Error("the positions in the names of " + folder.string() + ": " + e.what());
    }
  }
  return scan;
}

ViewFile read_view(const ImportedView& view) {
  ViewFile f;
  f.bytes = read_file(view.file);
  f.image = decode_image_file(f.bytes, view.file);
  return f;
}

namespace {

std::string size_text(int w, int h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

Error size_mismatch(const ImportedView& view, const Image& image, const ImportedView& first, int w,
                    int h) {
  return Error(view.file.string() + " is " + size_text(image.width, image.height) +
               ", the first view (" + first.file.filename().string() + ") is " + size_text(w, h) +
               ": all views must have one size");
}

}  // namespace

std::vector<Image> read_views(const ImportScan& scan, int threads, Progress* progress) {
  std::vector<Image> images(scan.views.size());
  parallel_for(static_cast<int>(scan.views.size()), threads, [&](int camera) {
    images[static_cast<std::size_t>(camera)] =
        read_view(scan.views[static_cast<std::size_t>(camera)]).image;
    if (progress != nullptr) progress->advance();
  });
  if (progress != nullptr) progress->finish();
  for (std::size_t c = 1; c < images.size(); ++c) {
    if (images[c].width != images[0].width || images[c].height != images[0].height) {
      throw size_mismatch(scan.views[c], images[c], scan.views[0], images[0].width,
                          images[0].height);
    }
  }
  return images;
}

DatasetSpec import_spec(const ImportScan& scan, const ViewFile& first) {
  const ImportOptions& o = scan.options;
  DatasetSpec spec;
  SlabGeometry& g = spec.geometry;
  g.cameras_u = scan.cameras_u;
  g.cameras_v = scan.cameras_v;
  g.image_width = first.image.width;
  g.image_height = first.image.height;
  if (o.camera_spacing) {
    g.camera_spacing_u = g.camera_spacing_v = *o.camera_spacing;
  } else if (scan.fit) {
    g.camera_spacing_u = scan.fit->spacing_j;
    g.camera_spacing_v = scan.fit->spacing_k;
  } else {
    throw Error(
        "the file names carry no camera positions (the pattern has no {x} and {y}): give the "
        "camera spacing");
  }
  if (!(g.camera_spacing_u > 0) || !(g.camera_spacing_v > 0) ||
      !std::isfinite(g.camera_spacing_u) || !std::isfinite(g.camera_spacing_v)) {
    throw Error("camera spacing must be positive");
  }
  const double half_extent = 0.5 * std::max((g.cameras_u - 1) * g.camera_spacing_u,
                                            (g.cameras_v - 1) * g.camera_spacing_v);
  g.focal_distance = o.focal_distance.value_or(4.0 * half_extent);
  if (o.fov_degrees && !(*o.fov_degrees > 0 && *o.fov_degrees < 179))
    throw Error("field of view must be in (0, 179) degrees");
  if (o.pixel_pitch && !(*o.pixel_pitch > 0 && std::isfinite(*o.pixel_pitch)))
    throw Error("pixel pitch must be positive");
  const double half_width =
      o.fov_degrees ? g.focal_distance * std::tan(0.5 * *o.fov_degrees * std::numbers::pi / 180.0)
                    : half_extent;
  g.pixel_pitch_s = g.pixel_pitch_t = o.pixel_pitch.value_or(2.0 * half_width / g.image_width);
  spec.background = o.background;

  nlohmann::json storage = {{"encoding", to_string(o.encoding)}};
  switch (o.encoding) {
    case ImportEncoding::kKeep: {
      if (!is_jpeg(first.bytes)) {
        throw Error(scan.views[0].file.string() +
                    " is not a JPEG: --encoding keep stores the source JPEG files as they are; use "
                    "jpeg or raw");
      }
      if (o.tile_size.value_or(0) != 0)
        throw Error("kept JPEG files are stored whole: tiling needs --encoding jpeg or raw");
      JpegCodec codec;
      const JpegHeader header = codec.header(first.bytes);
      if (!header.subsampling) {
        throw Error(scan.views[0].file.string() +
                    " has chroma subsampling other than 4:4:4 and 4:2:0, which datasets "
                    "do not record: use --encoding jpeg or raw");
      }
      const JpegQuality quality = estimate_jpeg_quality(first.bytes);
      spec.encoding = Encoding::kJpeg;
      spec.subsampling = *header.subsampling;
      spec.jpeg_quality = quality.quality;
      spec.tile_size = 0;
      storage["quality_estimate"] = quality.quality;
      storage["quality_estimate_exact"] = quality.exact;
      break;
    }
    case ImportEncoding::kJpeg:
      spec.encoding = Encoding::kJpeg;
      spec.jpeg_quality = o.jpeg_quality;
      spec.subsampling = o.subsampling;
      spec.tile_size = o.tile_size.value_or(64);
      break;
    case ImportEncoding::kRaw:
      spec.encoding = Encoding::kRaw;
      spec.tile_size = o.tile_size.value_or(64);
      break;
  }
  validate(spec);

  nlohmann::json provenance = {
      {"generator", "lfgen import"},
      {"source",
       {{"folder", fs::absolute(o.folder).lexically_normal().string()},
        {"pattern", o.pattern},
        {"views", scan.views.size()},
        {"rows", {scan.first_row, scan.first_row + scan.cameras_v - 1}},
        {"columns", {scan.first_col, scan.first_col + scan.cameras_u - 1}},
        {"rows_go", to_string(o.rows_go)},
        {"cols_go", to_string(o.cols_go)},
        {"skipped_files", scan.skipped.size()}}},
      {"storage", storage},
      {"geometry_choices",
       {{"camera_spacing", o.camera_spacing ? "given" : "fitted to the recorded positions"},
        {"focal_distance", o.focal_distance ? "given" : "4 x the camera grid's half extent"},
        {"fov_degrees", 2.0 * std::atan(0.5 * g.image_width * g.pixel_pitch_s / g.focal_distance) *
                            180.0 / std::numbers::pi},
        {"fov", o.pixel_pitch   ? "from the given pixel pitch"
                : o.fov_degrees ? "given"
                                : "the focal rectangle as wide as the camera grid"}}}};
  if (scan.first_index) {
    const int last = *scan.first_index + scan.cameras_u * scan.cameras_v - 1;
    provenance["source"]["indices"] = {*scan.first_index, last};
    provenance["source"]["grid"] = {scan.cameras_u, scan.cameras_v};
  }
  if (scan.fit) {
    const GridFit& f = *scan.fit;
    provenance["grid_fit"] = {{"units", "as recorded in the file names"},
                              {"origin", {f.origin.x, f.origin.y}},
                              {"step_j", {f.step_j.x, f.step_j.y}},
                              {"step_k", {f.step_k.x, f.step_k.y}},
                              {"spacing", {f.spacing_j, f.spacing_k}},
                              {"angle_degrees", f.angle_degrees},
                              {"rms_residual", f.rms_residual},
                              {"max_residual", f.max_residual},
                              {"rms_residual_spacings", f.rms_residual / f.mean_spacing()},
                              {"max_residual_spacings", f.max_residual / f.mean_spacing()},
                              {"worst_file", scan.views[f.worst].file.filename().string()}};
    // Where each camera really was, in the dataset's world coordinates: its recorded position
    // through the fit's grid coordinates.
    nlohmann::json positions = nlohmann::json::array();
    for (const ImportedView& view : scan.views) {
      const PlanePoint grid = f.grid_coordinates(*view.recorded);
      positions.push_back({view.j, view.k, g.u0() + grid.x * g.camera_spacing_u,
                           g.v0() + grid.y * g.camera_spacing_v});
    }
    provenance["recorded_positions"] = positions;
  }
  spec.provenance = provenance;
  return spec;
}

std::optional<SceneFocus> estimate_imported_focus(const ImportScan& scan, const SlabGeometry& g) {
  LightFieldView light_field{
      g, std::vector<const std::uint8_t*>(static_cast<std::size_t>(g.camera_count()), nullptr)};
  std::vector<Image> images;
  const std::vector<int> cameras = scene_focus_cameras(g);
  images.reserve(cameras.size());
  for (const int camera : cameras) {
    const ImportedView& view = scan.views[static_cast<std::size_t>(camera)];
    images.push_back(read_view(view).image);
    if (images.back().width != g.image_width || images.back().height != g.image_height)
      throw size_mismatch(view, images.back(), scan.views[0], g.image_width, g.image_height);
    light_field.images[static_cast<std::size_t>(camera)] = images.back().pixels.data();
  }
  return estimate_scene_focus(light_field, focus_range(g, std::nullopt));
}

void write_imported_dataset(const ImportScan& scan, const DatasetSpec& spec,
                            const fs::path& directory, bool replace, int threads,
                            Progress* progress, const std::function<bool()>& stop) {
  const SlabGeometry& g = spec.geometry;
  const bool keep = scan.options.encoding == ImportEncoding::kKeep;
  DatasetWriter writer(directory, spec, replace);
  parallel_for(static_cast<int>(scan.views.size()), threads, [&](int camera) {
    if (stop && stop()) throw Error("interrupted; no dataset was written");
    const ImportedView& view = scan.views[static_cast<std::size_t>(camera)];
    const ViewFile file = read_view(view);
    if (file.image.width != g.image_width || file.image.height != g.image_height) {
      throw size_mismatch(view, file.image, scan.views[0], g.image_width, g.image_height);
    }
    if (keep) {
      if (!is_jpeg(file.bytes))
        throw Error(view.file.string() +
                    " is not a JPEG, and --encoding keep stores JPEG files only");
      JpegCodec codec;
      if (codec.header(file.bytes).subsampling != spec.subsampling) {
        throw Error(view.file.string() + " has other chroma subsampling than the first view (" +
                    to_string(spec.subsampling) + "): use --encoding jpeg or raw");
      }
      writer.add_encoded_image(camera, file.bytes);
    } else {
      writer.add_image(camera, file.image);
    }
    if (progress != nullptr) progress->advance();
  });
  if (progress != nullptr) progress->finish();
  writer.commit();
}

}  // namespace lf
