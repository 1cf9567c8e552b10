#include "render/scheme.h"

#include "common/error.h"

namespace lf {

std::string to_string(Scheme scheme) {
  switch (scheme) {
    case Scheme::kNearest:
      return "nearest";
    case Scheme::kUVBilinear:
      return "uv-bilinear";
    case Scheme::kSTBilinear:
      return "st-bilinear";
    case Scheme::kQuadrilinear:
      return "quadrilinear";
    case Scheme::kDepthCorrected:
      return "depth-corrected";
  }
  return "unknown";
}

Scheme parse_scheme(std::string_view text) {
  for (Scheme s : kPlaneSchemes) {
    if (text == to_string(s)) return s;
  }
  if (text == to_string(Scheme::kDepthCorrected) || text == "e") return Scheme::kDepthCorrected;
  if (text == "a") return Scheme::kNearest;
  if (text == "b") return Scheme::kUVBilinear;
  if (text == "c") return Scheme::kSTBilinear;
  if (text == "d") return Scheme::kQuadrilinear;
  throw Error("unknown scheme '" + std::string(text) +
              "' (nearest, uv-bilinear, st-bilinear, quadrilinear, depth-corrected, or a-e)");
}

}  // namespace lf
