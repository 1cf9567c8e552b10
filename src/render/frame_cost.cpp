#include "render/frame_cost.h"

#include "render/kernel.h"

namespace lf {

FrameCost frame_cost(const SlabGeometry& g, const Viewer& viewer, Scheme scheme) {
  validate(g);
  validate(g, viewer);
  FrameCost cost;
  cost.pixels =
      static_cast<std::uint64_t>(viewer.width) * static_cast<std::uint64_t>(viewer.height);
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
