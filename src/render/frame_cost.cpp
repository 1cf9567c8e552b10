#include "render/frame_cost.h"

#include "render/kernel.h"

namespace lf {

FrameCost frame_cost(const SlabGeometry& g, const Viewer& viewer, Scheme scheme) {
  validate(g);
  validate(g, viewer);
  FrameCost cost;
  cost.pixels = static_cast<std::uint64_t>(viewer.width) * static_cast<std::uint64_t>(viewer.height);
  const detail::FramePlan plan = detail::make_frame_plan(g, viewer);
  detail::dispatch_scheme(scheme, [&]<Scheme S>() {
    for (int y = 0; y < viewer.height; ++y) {
      detail::for_each_pixel_in_row<S>(
          plan, y, [](int) {},
          [&](int, const detail::AxisTaps& u, const detail::AxisTaps& v, const detail::AxisTaps& s,
              const detail::AxisTaps& t) {
            ++cost.covered;
            cost.samples += static_cast<std::uint64_t>(u.count * v.count * s.count * t.count);
          });
    }
  });
  return cost;
}

}  // namespace lf
