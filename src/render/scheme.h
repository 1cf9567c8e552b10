// The four interpolation schemes of the thesis (its equations 4.1-4.5).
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
};

inline constexpr std::array<Scheme, 4> kAllSchemes = {Scheme::kNearest, Scheme::kUVBilinear,
                                                      Scheme::kSTBilinear, Scheme::kQuadrilinear};

// "nearest", "uv-bilinear", "st-bilinear", "quadrilinear".
std::string to_string(Scheme scheme);
// Accepts the names above and the thesis's letters a-d; throws lf::Error otherwise.
Scheme parse_scheme(std::string_view text);

constexpr bool bilinear_in_uv(Scheme s) {
  return s == Scheme::kUVBilinear || s == Scheme::kQuadrilinear;
}
constexpr bool bilinear_in_st(Scheme s) {
  return s == Scheme::kSTBilinear || s == Scheme::kQuadrilinear;
}

}  // namespace lf
