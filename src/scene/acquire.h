// Ray tracing the scene into light field images and into ground-truth novel views.
#pragma once

#include <optional>
#include <vector>

#include "common/image.h"

#include "render/focus.h"
#include "render/geometry.h"
#include "scene/scene.h"

namespace lf {

// Camera (j, k)'s image: raster pixel (x, y) is the mean radiance of samples_per_axis^2 rays
// from the camera centre through a stratified grid of points in that pixel's focal-plane cell.
Image acquire_camera_image(const Scene& scene, const SlabGeometry& geometry, int j, int k,
                           int samples_per_axis);

// Camera (j, k)'s exact depth map (render/depth_map.h): raster pixel (x, y) holds -z of the first
// surface the ray from the camera centre through the pixel's centre on the focal plane meets,
// +infinity where it meets none. One ray per pixel whatever the images' supersampling: the depth
// of the pixel's centre, not a mean over surfaces.
std::vector<float> acquire_camera_depth(const Scene& scene, const SlabGeometry& geometry, int j,
                                        int k);

// The depths the cameras see: the first surfaces met by the rays of every fourth pixel (each axis)
// of the grid's corner and centre cameras, as distances in front of the camera plane, and the
// plane that renders them best (scene_focus_of_depths). Nothing if no ray meets a surface.
std::optional<SceneFocus> measure_scene_focus(const Scene& scene, const SlabGeometry& geometry);

// The novel view ray traced directly: a pixel whose centre ray misses the slab gets
// `background` (as in the light field renderer); the others the mean of samples_per_axis^2
// stratified rays through the pixel. Rows are split across `threads`.
Image ground_truth_view(const Scene& scene, const SlabGeometry& geometry, const Viewer& viewer,
                        Rgb8 background, int samples_per_axis, int threads);

}  // namespace lf
