#include "scene/acquire.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/parallel.h"

namespace lf {
namespace {

std::uint8_t to8(double v) {
  return static_cast<std::uint8_t>(std::clamp(std::floor(v * 255.0 + 0.5), 0.0, 255.0));
}

Rgb8 to_rgb8(Vec3 c) {
  return {to8(c.x), to8(c.y), to8(c.z)};
}

// Offsets of the n x n stratified sub-pixel sample centres, relative to the pixel centre.
double sub_offset(int i, int n) {
  return (i + 0.5) / n - 0.5;
}

}  // namespace

Image acquire_camera_image(const Scene& scene, const SlabGeometry& g, int j, int k, int n) {
  Image image(g.image_width, g.image_height);
  const Vec3 camera = g.camera_position(j, k);
  const double inv = 1.0 / (n * n);
  for (int y = 0; y < g.image_height; ++y) {
    for (int x = 0; x < g.image_width; ++x) {
      Vec3 sum;
      for (int sy = 0; sy < n; ++sy) {
        for (int sx = 0; sx < n; ++sx) {
          const Vec3 target = g.focal_point(x + sub_offset(sx, n), y + sub_offset(sy, n));
          sum = sum + scene.trace(camera, target - camera);
        }
      }
      image.set(x, y, to_rgb8(sum * inv));
    }
  }
  return image;
}

std::vector<float> acquire_camera_depth(const Scene& scene, const SlabGeometry& g, int j, int k) {
  std::vector<float> depth(static_cast<std::size_t>(g.image_width) * g.image_height);
  const Vec3 camera = g.camera_position(j, k);
  std::size_t i = 0;
  for (int y = 0; y < g.image_height; ++y) {
    for (int x = 0; x < g.image_width; ++x, ++i) {
      const std::optional<Vec3> hit = scene.first_hit(camera, g.focal_point(x, y) - camera);
      depth[i] = hit ? static_cast<float>(-hit->z) : std::numeric_limits<float>::infinity();
    }
  }
  return depth;
}

std::optional<SceneFocus> measure_scene_focus(const Scene& scene, const SlabGeometry& g) {
  double nearest = std::numeric_limits<double>::infinity(), farthest = 0;
  const int corners_u[] = {0, g.cameras_u - 1, 0, g.cameras_u - 1, g.cameras_u / 2};
  const int corners_v[] = {0, 0, g.cameras_v - 1, g.cameras_v - 1, g.cameras_v / 2};
  for (int c = 0; c < 5; ++c) {
    const Vec3 camera = g.camera_position(corners_u[c], corners_v[c]);
    for (int y = 0; y < g.image_height; y += 4) {
      for (int x = 0; x < g.image_width; x += 4) {
        const std::optional<Vec3> hit = scene.first_hit(camera, g.focal_point(x, y) - camera);
        if (!hit || !(-hit->z > 0)) continue;
        nearest = std::min(nearest, -hit->z);
        farthest = std::max(farthest, -hit->z);
      }
    }
  }
  if (!(nearest <= farthest)) return std::nullopt;
  return scene_focus_of_depths(nearest, farthest);
}

Image ground_truth_view(const Scene& scene, const SlabGeometry& g, const Viewer& viewer,
                        Rgb8 background, int n, int threads) {
  validate(g, viewer);
  Image image(viewer.width, viewer.height);
  const ViewerRays rays(viewer);
  const double inv = 1.0 / (n * n);
  parallel_for(viewer.height, threads, [&](int y) {
    for (int x = 0; x < viewer.width; ++x) {
      SlabHit hit;
      if (!intersect_slab(g, rays(x, y), hit)) {
        image.set(x, y, background);
        continue;
      }
      Vec3 sum;
      for (int sy = 0; sy < n; ++sy) {
        for (int sx = 0; sx < n; ++sx) {
          const Ray ray = rays(x + sub_offset(sx, n), y + sub_offset(sy, n));
          sum = sum + scene.trace(ray.origin, ray.direction);
        }
      }
      image.set(x, y, to_rgb8(sum * inv));
    }
  });
  return image;
}

}  // namespace lf
