// Navigation paths: sequences of viewpoints a simulated user visits, in a plain CSV file
// (docs/client.md). Viewpoints are the thesis's (Vx, Vy, Vz) (render/geometry.h), so one path
// fits every dataset; an optional look-at uses the same normalised units (the focal-plane
// centre is (0, 0, -1)).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "common/vec3.h"
#include "render/geometry.h"

namespace lf::client {

struct PathPoint {
  double time_s = 0;            // when it was visited, from the path's start
  Vec3 view;                    // (Vx, Vy, Vz)
  std::optional<Vec3> look_at;  // normalised; default the focal-plane centre
};

struct Path {
  std::string name;
  std::vector<PathPoint> points;
};

// Reads a path file; throws lf::Error naming the file and line.
Path read_path(const std::filesystem::path& file);
std::string format_path(const Path& path);
void write_path(const std::filesystem::path& file, const Path& path);  // atomic

// The viewer for one point of a path on a dataset: eye and look-at mapped from normalised
// units, the fitting field of view at the eye's distance, y up.
Viewer viewer_at(const SlabGeometry& geometry, const PathPoint& point, int width, int height);

// The recorded path of the thesis's section 4.3: (0,0,4), then ten points to the left and down.
Path thesis_path();

enum class PathKind { kThesis, kOrbit, kPan, kZoom, kRandom };
PathKind parse_path_kind(const std::string& text);  // thesis, orbit, pan, zoom, random

struct PathSpec {
  PathKind kind = PathKind::kOrbit;
  int points = 100;
  double frame_interval_s = 1.0 / 30;
  double radius = 0.5;                // orbit: radius in (Vx, Vy)
  double depth = 4;                   // Vz for orbit, pan, random
  double zoom_from = 6, zoom_to = 2;  // zoom: Vz range
  std::uint64_t seed = 1;             // random
};
// Coherent paths (orbit, pan, zoom) move a small step per frame; random ones jump anywhere in
// the grid's extent.
Path generate_path(const PathSpec& spec);

}  // namespace lf::client
