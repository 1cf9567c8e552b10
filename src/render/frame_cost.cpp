#include "render/frame_cost.h"

#include "render/kernel.h"

namespace lf {

FrameCost frame_cost(const SlabGeometry& g, const Viewer& viewer, Scheme scheme) {
  validate(g);
  validate(g, viewer);
  FrameCost cost;
  cost.pixels =
      static_cast<std::uint64_t>(viewer.width) * static_cast<std::uint64_t>(viewer.height);
  if (needs_depth(scheme)) {
    // The depth-corrected scheme reads the cameras of uv-bilinear's cell, four pixels of each (its
    // samples depend on the depth maps: this counts those of cameras it may leave out, too).
    detail::for_each_covered_pixel(
        detail::make_frame_plan(g, viewer), Scheme::kUVBilinear, [&](const detail::PixelTaps& p) {
          ++cost.covered;
          cost.samples += static_cast<std::uint64_t>(4 * p.u.count * p.v.count);
        });
    return cost;
  }
  detail::for_each_covered_pixel(
      detail::make_frame_plan(g, viewer), scheme, [&](const detail::PixelTaps& p) {
        ++cost.covered;
        for (int b = 0; b < p.v.count; ++b) {
          for (int a = 0; a < p.u.count; ++a)
            cost.samples += static_cast<std::uint64_t>(p.s[a].count * p.t[b].count);
        }
      });
  return cost;
}

}  // namespace lf
