// Scene construction (seeded, deterministic), a bounding volume hierarchy over its primitives
// (binned surface-area heuristic), and a Whitted-style shader with one shadow ray.
#include "scene/scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "common/error.h"

namespace lf {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// splitmix64: small, fast and identical on every platform (std distributions are not).
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

 private:
  std::uint64_t state_;
};

std::uint32_t hash3(std::int64_t x, std::int64_t y, std::int64_t z) {
  std::uint64_t h = static_cast<std::uint64_t>(x) * 0x8DA6B343ull ^
                    static_cast<std::uint64_t>(y) * 0xD8163841ull ^
                    static_cast<std::uint64_t>(z) * 0xCB1AB31Full;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return static_cast<std::uint32_t>(h);
}

enum class Pattern { kSolid, kChecker, kStripes, kCells };

struct Material {
  Vec3 a, b;  // the pattern's two colours
  Pattern pattern = Pattern::kSolid;
  double frequency = 1;  // cells per scene unit
  double specular = 0;
};

Vec3 albedo(const Material& m, Vec3 p) {
  const double f = m.frequency;
  switch (m.pattern) {
    case Pattern::kSolid:
      return m.a;
    case Pattern::kChecker: {
      const auto cell = static_cast<std::int64_t>(std::floor(p.x * f)) +
                        static_cast<std::int64_t>(std::floor(p.y * f)) +
                        static_cast<std::int64_t>(std::floor(p.z * f));
      return (cell & 1) ? m.a : m.b;
    }
    case Pattern::kStripes: {
      const auto stripe = static_cast<std::int64_t>(std::floor((p.x + 0.5 * p.y + 0.25 * p.z) * f));
      return (stripe & 1) ? m.a : m.b;
    }
    case Pattern::kCells: {
      const std::uint32_t h = hash3(static_cast<std::int64_t>(std::floor(p.x * f)),
                                    static_cast<std::int64_t>(std::floor(p.y * f)),
                                    static_cast<std::int64_t>(std::floor(p.z * f)));
      const double w = (h & 0xFFFF) / 65535.0;
      return m.a * w + m.b * (1 - w);
    }
  }
  return m.a;
}

struct Primitive {
  enum class Kind : std::uint8_t { kSphere, kBox };
  Kind kind = Kind::kSphere;
  int material = 0;
  Vec3 center;
  Vec3 half;                    // box half extents; a sphere's radius is half.x
  double cos_y = 1, sin_y = 0;  // box orientation: rotated about x, then about y
  double cos_x = 1, sin_x = 0;

  Vec3 to_local(Vec3 v) const {
    const Vec3 a{cos_y * v.x - sin_y * v.z, v.y, sin_y * v.x + cos_y * v.z};
    return {a.x, cos_x * a.y + sin_x * a.z, -sin_x * a.y + cos_x * a.z};
  }
  Vec3 to_world(Vec3 v) const {
    const Vec3 a{v.x, cos_x * v.y - sin_x * v.z, sin_x * v.y + cos_x * v.z};
    return {cos_y * a.x + sin_y * a.z, a.y, -sin_y * a.x + cos_y * a.z};
  }
};

struct Bounds {
  Vec3 lo{kInf, kInf, kInf};
  Vec3 hi{-kInf, -kInf, -kInf};
  void grow(Vec3 p) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  void grow(const Bounds& b) {
    grow(b.lo);
    grow(b.hi);
  }
  double area() const {
    const Vec3 d = hi - lo;
    return d.x < 0 ? 0 : 2 * (d.x * d.y + d.y * d.z + d.z * d.x);
  }
  Vec3 centre() const { return (lo + hi) * 0.5; }
};

double axis(Vec3 v, int a) {
  return a == 0 ? v.x : a == 1 ? v.y : v.z;
}

Bounds bounds_of(const Primitive& p) {
  Bounds b;
  if (p.kind == Primitive::Kind::kSphere) {
    const Vec3 r{p.half.x, p.half.x, p.half.x};
    b.grow(p.center - r);
    b.grow(p.center + r);
    return b;
  }
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 local{(corner & 1) ? p.half.x : -p.half.x, (corner & 2) ? p.half.y : -p.half.y,
                     (corner & 4) ? p.half.z : -p.half.z};
    b.grow(p.center + p.to_world(local));
  }
  return b;
}

struct Hit {
  double t = kInf;
  Vec3 normal;
  Vec3 local;  // hit point in the primitive's frame, for its texture
  int primitive = -1;
};

// Nearest intersection with t in (t_min, hit.t); updates hit.
bool intersect(const Primitive& p, int index, Vec3 o, Vec3 d, double t_min, Hit& hit) {
  if (p.kind == Primitive::Kind::kSphere) {
    const Vec3 oc = o - p.center;
    const double a = dot(d, d);
    const double b = dot(oc, d);
    const double c = dot(oc, oc) - p.half.x * p.half.x;
    const double disc = b * b - a * c;
    if (disc < 0) return false;
    const double root = std::sqrt(disc);
    // The numerically stable pair of roots.
    const double q = b > 0 ? -(b + root) : -(b - root);
    double t0 = q / a, t1 = q != 0 ? c / q : t0;
    if (t0 > t1) std::swap(t0, t1);
    const double t = t0 > t_min ? t0 : t1;
    if (!(t > t_min && t < hit.t)) return false;
    hit.t = t;
    hit.local = o + d * t - p.center;
    hit.normal = hit.local / p.half.x;
    hit.primitive = index;
    return true;
  }
  const Vec3 lo = p.to_local(o - p.center);
  const Vec3 ld = p.to_local(d);
  double t_near = -kInf, t_far = kInf;
  int near_axis = 0;
  double near_sign = 1;
  for (int a = 0; a < 3; ++a) {
    const double oa = axis(lo, a), da = axis(ld, a), h = axis(p.half, a);
    if (da == 0) {
      if (oa < -h || oa > h) return false;
      continue;
    }
    double ta = (-h - oa) / da, tb = (h - oa) / da;
    double sign = -1;
    if (ta > tb) {
      std::swap(ta, tb);
      sign = 1;
    }
    if (ta > t_near) {
      t_near = ta;
      near_axis = a;
      near_sign = sign;
    }
    t_far = std::min(t_far, tb);
    if (t_near > t_far) return false;
  }
  if (!(t_near > t_min && t_near < hit.t)) return false;  // rays start outside every box
  hit.t = t_near;
  hit.local = lo + ld * t_near;
  const Vec3 n_local{near_axis == 0 ? near_sign : 0, near_axis == 1 ? near_sign : 0,
                     near_axis == 2 ? near_sign : 0};
  hit.normal = p.to_world(n_local);
  hit.primitive = index;
  return true;
}

struct Node {
  Bounds bounds;
  int first = 0;  // leaf: first primitive; interior: index of the second child
  int count = 0;  // primitives in a leaf, 0 for an interior node (first child follows it)
  int axis = 0;
};

}  // namespace

struct Scene::Impl {
  std::vector<Material> materials;
  std::vector<Primitive> primitives;
  std::vector<Node> nodes;
  Vec3 light = normalize(Vec3{-0.45, 0.7, 0.55});  // towards the light
  Vec3 sky{0.18, 0.2, 0.24};

  void build_bvh();
  int build_node(std::vector<int>& order, std::vector<Bounds>& boxes, int begin, int end);
  bool closest(Vec3 o, Vec3 d, double t_min, Hit& hit) const;
  bool closest_exhaustive(Vec3 o, Vec3 d, double t_min, Hit& hit) const;
  bool occluded(Vec3 o, Vec3 d, bool hierarchy) const;
};

void Scene::Impl::build_bvh() {
  std::vector<Bounds> boxes(primitives.size());
  std::vector<int> order(primitives.size());
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    boxes[i] = bounds_of(primitives[i]);
    order[i] = static_cast<int>(i);
  }
  nodes.reserve(2 * primitives.size());
  build_node(order, boxes, 0, static_cast<int>(order.size()));
  std::vector<Primitive> sorted(primitives.size());
  for (std::size_t i = 0; i < order.size(); ++i)
    sorted[i] = primitives[static_cast<std::size_t>(order[i])];
  primitives = std::move(sorted);
}

int Scene::Impl::build_node(std::vector<int>& order, std::vector<Bounds>& boxes, int begin,
                            int end) {
  const int index = static_cast<int>(nodes.size());
  nodes.emplace_back();
  Bounds all, centres;
  for (int i = begin; i < end; ++i) {
    all.grow(boxes[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])]);
    centres.grow(boxes[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])].centre());
  }
  nodes[static_cast<std::size_t>(index)].bounds = all;
  const int n = end - begin;
  const auto make_leaf = [&] {
    nodes[static_cast<std::size_t>(index)].first = begin;
    nodes[static_cast<std::size_t>(index)].count = n;
    return index;
  };
  if (n <= 2) return make_leaf();

  // Binned SAH: 16 bins along each axis of the centroid bounds; keep the cheapest split.
  constexpr int kBins = 16;
  double best_cost = kInf;
  int best_axis = -1, best_split = 0;
  for (int a = 0; a < 3; ++a) {
    const double lo = axis(centres.lo, a), hi = axis(centres.hi, a);
    if (hi - lo < 1e-12) continue;
    std::array<Bounds, kBins> bin_bounds;
    std::array<int, kBins> bin_count{};
    const double scale = kBins / (hi - lo);
    for (int i = begin; i < end; ++i) {
      const Bounds& b = boxes[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])];
      const int bin = std::min(kBins - 1, static_cast<int>((axis(b.centre(), a) - lo) * scale));
      bin_bounds[static_cast<std::size_t>(bin)].grow(b);
      ++bin_count[static_cast<std::size_t>(bin)];
    }
    std::array<double, kBins> right_area{};
    std::array<int, kBins> right_count{};
    Bounds acc;
    int count = 0;
    for (int b = kBins - 1; b > 0; --b) {
      acc.grow(bin_bounds[static_cast<std::size_t>(b)]);
      count += bin_count[static_cast<std::size_t>(b)];
      right_area[static_cast<std::size_t>(b)] = acc.area();
      right_count[static_cast<std::size_t>(b)] = count;
    }
    acc = Bounds{};
    count = 0;
    for (int b = 0; b < kBins - 1; ++b) {
      acc.grow(bin_bounds[static_cast<std::size_t>(b)]);
      count += bin_count[static_cast<std::size_t>(b)];
      const int right = right_count[static_cast<std::size_t>(b + 1)];
      if (count == 0 || right == 0) continue;
      const double cost = acc.area() * count + right_area[static_cast<std::size_t>(b + 1)] * right;
      if (cost < best_cost) {
        best_cost = cost;
        best_axis = a;
        best_split = b;
      }
    }
  }
  if (best_axis < 0 || best_cost >= all.area() * n) return make_leaf();

  const double lo = axis(centres.lo, best_axis), hi = axis(centres.hi, best_axis);
  const double scale = kBins / (hi - lo);
  const auto middle = std::partition(order.begin() + begin, order.begin() + end, [&](int p) {
    const int bin =
        std::min(kBins - 1,
                 static_cast<int>(
                     (axis(boxes[static_cast<std::size_t>(p)].centre(), best_axis) - lo) * scale));
    return bin <= best_split;
  });
  const int mid = static_cast<int>(middle - order.begin());
  if (mid == begin || mid == end) return make_leaf();
  nodes[static_cast<std::size_t>(index)].axis = best_axis;
  build_node(order, boxes, begin, mid);
  const int second = build_node(order, boxes, mid, end);
  nodes[static_cast<std::size_t>(index)].first = second;
  return index;
}

namespace {

bool hits_bounds(const Bounds& b, Vec3 o, Vec3 inv, double t_max) {
  double t0 = (b.lo.x - o.x) * inv.x, t1 = (b.hi.x - o.x) * inv.x;
  double t_near = std::min(t0, t1), t_far = std::max(t0, t1);
  t0 = (b.lo.y - o.y) * inv.y;
  t1 = (b.hi.y - o.y) * inv.y;
  t_near = std::max(t_near, std::min(t0, t1));
  t_far = std::min(t_far, std::max(t0, t1));
  t0 = (b.lo.z - o.z) * inv.z;
  t1 = (b.hi.z - o.z) * inv.z;
  t_near = std::max(t_near, std::min(t0, t1));
  t_far = std::min(t_far, std::max(t0, t1));
  return t_near <= t_far && t_far > 0 && t_near < t_max;
}

}  // namespace

bool Scene::Impl::closest(Vec3 o, Vec3 d, double t_min, Hit& hit) const {
  const Vec3 inv{1 / d.x, 1 / d.y, 1 / d.z};
  const bool negative[3] = {d.x < 0, d.y < 0, d.z < 0};
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  bool found = false;
  while (top > 0) {
    const Node& node = nodes[static_cast<std::size_t>(stack[--top])];
    if (!hits_bounds(node.bounds, o, inv, hit.t)) continue;
    if (node.count > 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        found |= intersect(primitives[static_cast<std::size_t>(i)], i, o, d, t_min, hit);
      }
      continue;
    }
    const int first_child = static_cast<int>(&node - nodes.data()) + 1;
    // Visit the nearer child first: push the farther one below it.
    if (negative[node.axis]) {
      stack[top++] = first_child;
      stack[top++] = node.first;
    } else {
      stack[top++] = node.first;
      stack[top++] = first_child;
    }
  }
  return found;
}

bool Scene::Impl::closest_exhaustive(Vec3 o, Vec3 d, double t_min, Hit& hit) const {
  bool found = false;
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    found |= intersect(primitives[i], static_cast<int>(i), o, d, t_min, hit);
  }
  return found;
}

bool Scene::Impl::occluded(Vec3 o, Vec3 d, bool hierarchy) const {
  Hit hit;
  return hierarchy ? closest(o, d, 0.0, hit) : closest_exhaustive(o, d, 0.0, hit);
}

Scene::Scene(const SceneSpec& spec) : spec_(spec), impl_(std::make_unique<Impl>()) {
  validate(spec);
  Random random(spec.seed);
  Impl& s = *impl_;

  // Materials: the backdrop's fine black-and-white checker, then a palette for the objects.
  s.materials.push_back(
      {{0.85, 0.85, 0.8}, {0.12, 0.12, 0.14}, Pattern::kChecker, 10.0 / spec.extent, 0.0});
  constexpr int kPalette = 16;
  for (int i = 0; i < kPalette; ++i) {
    const double hue = random.uniform() * 2 * std::numbers::pi;
    const Vec3 colour{0.55 + 0.4 * std::cos(hue), 0.55 + 0.4 * std::cos(hue - 2.1),
                      0.55 + 0.4 * std::cos(hue + 2.1)};
    Material m;
    m.a = colour;
    m.b = colour * 0.35;
    m.pattern = static_cast<Pattern>(random.next() % 4);
    m.frequency = random.uniform(4, 30) / spec.extent;
    m.specular = random.uniform() < 0.5 ? random.uniform(0.2, 0.5) : 0.0;
    s.materials.push_back(m);
  }

  // The backdrop: a thin box behind the scene, wide enough to fill every ray of the slab.
  const double back_z = -spec.focal_distance - spec.depth - 0.1 * spec.extent;
  Primitive backdrop;
  backdrop.kind = Primitive::Kind::kBox;
  backdrop.material = 0;
  backdrop.center = {0, 0, back_z - 0.05 * spec.extent};
  backdrop.half = {6 * spec.extent, 6 * spec.extent, 0.05 * spec.extent};
  s.primitives.push_back(backdrop);

  // Objects: sizes shrink with their number so the cloud's coverage stays similar.
  const double size = 0.3 * spec.extent * std::cbrt(10.0 / spec.primitives);
  for (int i = 0; i < spec.primitives; ++i) {
    Primitive p;
    p.kind = random.uniform() < 0.55 ? Primitive::Kind::kSphere : Primitive::Kind::kBox;
    p.material = 1 + static_cast<int>(random.next() % kPalette);
    p.center = {random.uniform(-0.9, 0.9) * spec.extent, random.uniform(-0.9, 0.9) * spec.extent,
                -spec.focal_distance + random.uniform(-1, 1) * spec.depth};
    const double r = size * random.uniform(0.5, 1.5);
    if (p.kind == Primitive::Kind::kSphere) {
      p.half = {r, r, r};
    } else {
      p.half = {r * random.uniform(0.5, 1.1), r * random.uniform(0.5, 1.1),
                r * random.uniform(0.5, 1.1)};
      const double yaw = random.uniform() * 2 * std::numbers::pi, tilt = random.uniform(-0.6, 0.6);
      p.cos_y = std::cos(yaw);
      p.sin_y = std::sin(yaw);
      p.cos_x = std::cos(tilt);
      p.sin_x = std::sin(tilt);
    }
    s.primitives.push_back(p);
  }
  s.build_bvh();
}

Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

int Scene::primitive_count() const {
  return static_cast<int>(impl_->primitives.size());
}

Vec3 Scene::trace(Vec3 origin, Vec3 direction) const {
  return shade(origin, direction, true);
}

Vec3 Scene::trace_without_hierarchy(Vec3 origin, Vec3 direction) const {
  return shade(origin, direction, false);
}

std::optional<Vec3> Scene::first_hit(Vec3 origin, Vec3 direction) const {
  const Vec3 d = normalize(direction);
  Hit hit;
  if (!impl_->closest(origin, d, 0.0, hit)) return std::nullopt;
  return origin + d * hit.t;
}

Vec3 Scene::shade(Vec3 origin, Vec3 direction, bool hierarchy) const {
  const Impl& s = *impl_;
  const Vec3 d = normalize(direction);
  Hit hit;
  const bool found =
      hierarchy ? s.closest(origin, d, 0.0, hit) : s.closest_exhaustive(origin, d, 0.0, hit);
  if (!found) return s.sky;
  const Primitive& p = s.primitives[static_cast<std::size_t>(hit.primitive)];
  const Material& m = s.materials[static_cast<std::size_t>(p.material)];
  Vec3 n = normalize(hit.normal);
  if (dot(n, d) > 0) n = -n;
  const Vec3 point = origin + d * hit.t;
  const double lambert = std::max(0.0, dot(n, s.light));
  const bool lit =
      lambert > 0 && !s.occluded(point + n * (1e-7 * spec_.extent), s.light, hierarchy);
  const Vec3 base = albedo(m, hit.local);
  Vec3 colour = base * (0.28 + (lit ? 0.72 * lambert : 0.0));
  if (lit && m.specular > 0) {
    const Vec3 half = normalize(s.light - d);
    const double highlight = m.specular * std::pow(std::max(0.0, dot(n, half)), 40.0);
    colour = colour + Vec3{highlight, highlight, highlight};
  }
  return {std::clamp(colour.x, 0.0, 1.0), std::clamp(colour.y, 0.0, 1.0),
          std::clamp(colour.z, 0.0, 1.0)};
}

void validate(const SceneSpec& spec) {
  if (spec.primitives < 1 || spec.primitives > 2'000'000) {
    throw Error("scene primitives " + std::to_string(spec.primitives) +
                " out of range [1, 2000000]");
  }
  if (!(spec.focal_distance > 0) || !(spec.extent > 0) || !(spec.depth > 0) ||
      !std::isfinite(spec.focal_distance + spec.extent + spec.depth)) {
    throw Error("scene focal distance, extent and depth must be positive and finite");
  }
  if (spec.depth >= spec.focal_distance) {
    throw Error(
        "scene depth must be less than the focal distance (the scene must stay behind the camera "
        "plane)");
  }
}

}  // namespace lf
