// The procedural test scene that synthetic light fields are ray traced from: a finely
// checkered backdrop behind a cloud of textured spheres and boxes around the focal plane, lit
// by a directional light with hard shadows (static illumination). The scene is a pure function
// of its spec, so a dataset's manifest can name it and any program can rebuild it to ray trace
// the ground truth of a novel view.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/vec3.h"

namespace lf {

struct SceneSpec {
  std::uint64_t seed = 1;
  int primitives = 200;         // spheres and boxes, besides the backdrop
  double focal_distance = 4.0;  // the scene is centred on the focal plane z = -D
  double extent = 1.0;          // objects fill x, y in about [-extent, extent]
  double depth = 0.4;           // and z in [-D - depth, -D + depth]
};

// Throws lf::Error for unusable parameters (primitives outside [1, 2,000,000] etc.).
void validate(const SceneSpec& spec);

class Scene {
 public:
  explicit Scene(const SceneSpec& spec);
  ~Scene();
  Scene(Scene&&) noexcept;
  Scene& operator=(Scene&&) noexcept;

  const SceneSpec& spec() const { return spec_; }
  int primitive_count() const;  // including the backdrop

  // The radiance (display RGB in [0, 1]) arriving along the ray from `origin` in `direction`.
  Vec3 trace(Vec3 origin, Vec3 direction) const;
  // The same, testing every primitive instead of walking the hierarchy: for tests.
  Vec3 trace_without_hierarchy(Vec3 origin, Vec3 direction) const;
  // Where the ray first meets a surface (the backdrop included), or nothing.
  std::optional<Vec3> first_hit(Vec3 origin, Vec3 direction) const;

 private:
  struct Impl;
  Vec3 shade(Vec3 origin, Vec3 direction, bool hierarchy) const;
  SceneSpec spec_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lf
