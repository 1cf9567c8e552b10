// The fast renderer: per row, slab coordinates for a chunk of pixels in vectorised float
// arithmetic (kernel.h), then per pixel the scheme's taps and a weighted sum of at most 16
// camera pixels, skipping zero weights.
#include "render/render.h"

#include <thread>
#include <vector>

#include "common/error.h"
#include "render/kernel.h"

namespace lf {
namespace {

using detail::AxisTaps;

template <Scheme S>
void render_rows(const LightFieldView& lf, const detail::FramePlan& plan, Rgb8 background,
                 int y_begin, int y_end, Image& out) {
  const std::size_t image_width = static_cast<std::size_t>(lf.geometry.image_width);
  const int cameras_u = lf.geometry.cameras_u;
  const std::uint8_t* const* images = lf.images.data();
  for (int y = y_begin; y < y_end; ++y) {
    std::uint8_t* row = out.row(y);
    detail::for_each_pixel_in_row<S>(
        plan, y,
        [&](int x) {
          std::uint8_t* p = row + 3 * x;
          p[0] = background.r;
          p[1] = background.g;
          p[2] = background.b;
        },
        [&](int x, const AxisTaps& u, const AxisTaps& v, const AxisTaps& s, const AxisTaps& t) {
          float sum0 = 0, sum1 = 0, sum2 = 0;
          for (int iv = 0; iv < v.count; ++iv) {
            for (int iu = 0; iu < u.count; ++iu) {
              const std::uint8_t* image = images[v.index[iv] * cameras_u + u.index[iu]];
              const float w_uv = u.weight[iu] * v.weight[iv];
              for (int it = 0; it < t.count; ++it) {
                const std::uint8_t* line = image + 3 * image_width * static_cast<std::size_t>(t.index[it]);
                const float w_uvt = w_uv * t.weight[it];
                for (int is = 0; is < s.count; ++is) {
                  const std::uint8_t* q = line + 3 * s.index[is];
                  const float w = w_uvt * s.weight[is];
                  sum0 += w * q[0];
                  sum1 += w * q[1];
                  sum2 += w * q[2];
                }
              }
            }
          }
          // Weights sum to 1 within float rounding, so sums stay below 255.5.
          std::uint8_t* p = row + 3 * x;
          p[0] = static_cast<std::uint8_t>(std::min(sum0 + 0.5f, 255.0f));
          p[1] = static_cast<std::uint8_t>(std::min(sum1 + 0.5f, 255.0f));
          p[2] = static_cast<std::uint8_t>(std::min(sum2 + 0.5f, 255.0f));
        });
  }
}

}  // namespace

void render(const LightFieldView& lf, const Viewer& viewer, const RenderOptions& options, Image& out) {
  validate(lf.geometry);
  validate(lf.geometry, viewer);
  if (lf.images.size() != static_cast<std::size_t>(lf.geometry.camera_count())) {
    throw Error("light field has " + std::to_string(lf.images.size()) + " images, geometry needs " +
                std::to_string(lf.geometry.camera_count()));
  }
  if (out.width != viewer.width || out.height != viewer.height) out = Image(viewer.width, viewer.height);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  const int threads = std::clamp(options.threads, 1, std::max(1, viewer.height / 16));
  detail::dispatch_scheme(options.scheme, [&]<Scheme S>() {
    if (threads == 1) {
      render_rows<S>(lf, plan, options.background, 0, viewer.height, out);
      return;
    }
    std::vector<std::jthread> workers;
    for (int i = 1; i < threads; ++i) {
      workers.emplace_back([&, i] {
        render_rows<S>(lf, plan, options.background, viewer.height * i / threads,
                       viewer.height * (i + 1) / threads, out);
      });
    }
    render_rows<S>(lf, plan, options.background, 0, viewer.height / threads, out);
  });
}

}  // namespace lf
