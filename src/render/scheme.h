// The interpolation schemes: the four of the thesis (its equations 4.1-4.5), which interpolate on a
// focal plane, and the depth-corrected one, which interpolates on the scene's own surfaces.
#pragma once

#include <array>
#include <string>
#include <string_view>

namespace lf {

enum class Scheme {
  kNearest,       // (a) nearest in (u,v) and in (s,t)
  kUVBilinear,    // (b) bilinear in (u,v), nearest in (s,t): the default
  kSTBilinear,    // (c) nearest in (u,v), bilinear in (s,t)
  kQuadrilinear,  // (d) bilinear in both
  // (e) each ray through the depth of the surface it meets, from the light field's depth maps
  // (render/depth_map.h): bilinear in (u,v) over the cameras that see that point, bilinear in
  // (s,t) where it projects into each (docs/geometry.md "Depth-corrected rendering").
  kDepthCorrected,
};

// The thesis's four, which need nothing but the images.
inline constexpr std::array<Scheme, 4> kPlaneSchemes = {Scheme::kNearest, Scheme::kUVBilinear,
                                                        Scheme::kSTBilinear, Scheme::kQuadrilinear};

// "nearest", "uv-bilinear", "st-bilinear", "quadrilinear", "depth-corrected".
std::string to_string(Scheme scheme);
// Accepts the names above and the letters a-e; throws lf::Error otherwise.
Scheme parse_scheme(std::string_view text);

constexpr bool bilinear_in_uv(Scheme s) {
  return s == Scheme::kUVBilinear || s == Scheme::kQuadrilinear || s == Scheme::kDepthCorrected;
}
constexpr bool bilinear_in_st(Scheme s) {
  return s == Scheme::kSTBilinear || s == Scheme::kQuadrilinear || s == Scheme::kDepthCorrected;
}
// Whether the scheme reads the light field's depth maps.
constexpr bool needs_depth(Scheme s) {
  return s == Scheme::kDepthCorrected;
}

}  // namespace lf
