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
      detail::make_frame_plan(g, viewer), scheme,
      [&](const detail::AxisTaps& u, const detail::AxisTaps& v, const detail::AxisTaps& s,
          const detail::AxisTaps& t) {
        ++cost.covered;
        cost.samples += static_cast<std::uint64_t>(u.count * v.count * s.count * t.count);
      });
  return cost;
}

}  // namespace lf
