#include "client/path.h"

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "common/error.h"
#include "common/file_io.h"
#include "common/parse.h"

namespace lf::client {

namespace {

std::vector<std::string_view> split_commas(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(line.substr(start, comma == std::string_view::npos ? comma : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

}  // namespace

Path read_path(const std::filesystem::path& file) {
  Path path;
  path.name = file.stem().string();
  std::istringstream in(read_text_file(file));
  std::string line;
  int number = 0;
  double last_time = -1;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    const auto fields = split_commas(line);
    const auto where = [&] { return file.string() + ":" + std::to_string(number) + ": "; };
    if (fields.size() != 4 && fields.size() != 7) {
      throw Error(where() +
                  "expected 4 fields (time_s, vx, vy, vz) or 7 (and look-at x, y, z), found " +
                  std::to_string(fields.size()));
    }
    PathPoint p;
    try {
      p.time_s = parse_double(fields[0]);
      p.view = {parse_double(fields[1]), parse_double(fields[2]), parse_double(fields[3])};
      if (fields.size() == 7)
        p.look_at = Vec3{parse_double(fields[4]), parse_double(fields[5]), parse_double(fields[6])};
    } catch (const Error& e) {
      throw Error(where() + e.what());
    }
    if (p.time_s < last_time) throw Error(where() + "time goes backwards");
    if (p.view.z <= -1)
      throw Error(where() + "Vz must be greater than -1 (in front of the focal plane)");
    last_time = p.time_s;
    path.points.push_back(p);
  }
  if (path.points.empty()) throw Error(file.string() + ": the path has no points");
  return path;
}

std::string format_path(const Path& path) {
  std::ostringstream out;
  out << "# lightfield-serve navigation path: " << path.name << "\n"
      << "# time_s, vx, vy, vz[, look_x, look_y, look_z]: thesis viewpoints (docs/client.md)\n";
  out.precision(9);
  for (const PathPoint& p : path.points) {
    out << p.time_s << ", " << p.view.x << ", " << p.view.y << ", " << p.view.z;
    if (p.look_at) out << ", " << p.look_at->x << ", " << p.look_at->y << ", " << p.look_at->z;
    out << "\n";
  }
  return out.str();
}

void write_path(const std::filesystem::path& file, const Path& path) {
  write_file_atomic(file, format_path(path));
}

Viewer viewer_at(const SlabGeometry& g, const PathPoint& point, int width, int height) {
  const Vec3 eye = eye_from_thesis_viewpoint(g, point.view.x, point.view.y, point.view.z);
  Viewer v = default_viewer(g, eye, width, height);
  if (point.look_at) {
    v.look_at = eye_from_thesis_viewpoint(g, point.look_at->x, point.look_at->y, point.look_at->z);
    v.fov_y_degrees = fitting_fov_degrees(g, eye);
  }
  return v;
}

Path thesis_path() {
  static constexpr double kPoints[][2] = {{0, 0},
                                          {-0.649806, -0.375056},
                                          {-0.649806, -0.388139},
                                          {-0.675972, -0.357611},
                                          {-0.702139, -0.361972},
                                          {-0.767556, -0.379417},
                                          {-0.815528, -0.388139},
                                          {-0.828611, -0.388139},
                                          {-0.872222, -0.383778},
                                          {-0.894028, -0.375056},
                                          {-0.920195, -0.357611}};
  Path path;
  path.name = "thesis";
  double t = 0;
  for (const auto& p : kPoints) {
    path.points.push_back({t, {p[0], p[1], 4}, std::nullopt});
    t += 0.1;  // the thesis gives no times; its viewer drew about ten frames a second
  }
  return path;
}

PathKind parse_path_kind(const std::string& text) {
  if (text == "thesis") return PathKind::kThesis;
  if (text == "orbit") return PathKind::kOrbit;
  if (text == "pan") return PathKind::kPan;
  if (text == "zoom") return PathKind::kZoom;
  if (text == "random") return PathKind::kRandom;
  throw Error("unknown path kind '" + text + "' (thesis, orbit, pan, zoom, random)");
}

Path generate_path(const PathSpec& spec) {
  if (spec.kind == PathKind::kThesis) return thesis_path();
  if (spec.points < 2) throw Error("a path needs at least 2 points");
  Path path;
  std::uint64_t state = spec.seed;
  const auto uniform = [&state] {  // splitmix64: the same path on every platform
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  };
  for (int i = 0; i < spec.points; ++i) {
    const double f = static_cast<double>(i) / (spec.points - 1);
    PathPoint p;
    p.time_s = i * spec.frame_interval_s;
    switch (spec.kind) {
      case PathKind::kOrbit: {
        const double a = 2 * std::numbers::pi * f;
        p.view = {spec.radius * std::cos(a), spec.radius * std::sin(a), spec.depth};
        path.name = "orbit";
        break;
      }
      case PathKind::kPan:
        p.view = {-spec.radius + 2 * spec.radius * f,
                  0.2 * spec.radius * std::sin(2 * std::numbers::pi * f), spec.depth};
        path.name = "pan";
        break;
      case PathKind::kZoom:
        p.view = {0, 0, spec.zoom_from + (spec.zoom_to - spec.zoom_from) * f};
        path.name = "zoom";
        break;
      case PathKind::kRandom:
        p.view = {uniform() * 1.6 - 0.8, uniform() * 1.6 - 0.8,
                  spec.depth * (0.75 + 0.5 * uniform())};
        path.name = "random";
        break;
      case PathKind::kThesis:
        break;
    }
    path.points.push_back(p);
  }
  return path;
}

}  // namespace lf::client
