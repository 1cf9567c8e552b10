// The fast renderer: per row, slab coordinates and taps for a chunk of pixels in vectorised
// arithmetic (kernel.h), then per pixel the scheme's weighted sum of its camera samples in exact
// fixed-point integer arithmetic (blend.h), eight or sixteen pixels at a time where the processor
// has AVX2 or AVX-512: the chunk loops of the level simd_level() says (loops.h). Into RGB8, or
// into YCbCr planes through a row band (ycc.h).
#include "render/render.h"

#include <algorithm>
#include <thread>
#include <vector>

#include "common/error.h"
#include "render/blend.h"
#include "render/kernel.h"
#include "render/loops.h"
#include "render/ycc.h"

namespace lf {
namespace {

// Row y of the frame into `row`.
void render_row(const detail::ChunkLoops& loops, const detail::Sources& src,
                const detail::FramePlan& plan, Rgb8 background, int y, detail::ChunkTaps& t,
                std::uint8_t* row) {
  const detail::RowForms forms = detail::row_forms(plan, y, loops.scheme);
  for (int x0 = 0; x0 < plan.width; x0 += detail::kChunk) {
    loops.render(plan, forms, x0, std::min(detail::kChunk, plan.width - x0), t, src, background,
                 row + 3 * x0);
  }
}

void render_rows(const detail::ChunkLoops& loops, const detail::Sources& src,
                 const detail::FramePlan& plan, Rgb8 background, int y_begin, int y_end,
                 Image& out) {
  detail::ChunkTaps t;
  for (int y = y_begin; y < y_end; ++y) render_row(loops, src, plan, background, y, t, out.row(y));
}

void render_rows(const detail::ChunkLoops& loops, const detail::Sources& src,
                 const detail::FramePlan& plan, Rgb8 background, int y_begin, int y_end,
                 YuvImage& out) {
  detail::ChunkTaps t;
  detail::render_ycc_rows(
      detail::ycc_loops(), y_begin, y_end,
      [&](int y, std::uint8_t* row) { render_row(loops, src, plan, background, y, t, row); }, out);
}

void check_images(const LightFieldView& lf) {
  if (lf.images.size() != static_cast<std::size_t>(lf.geometry.camera_count())) {
    throw Error("light field has " + std::to_string(lf.images.size()) + " images, geometry needs " +
                std::to_string(lf.geometry.camera_count()));
  }
}

}  // namespace

void render(const LightFieldView& lf, const Viewer& viewer, const RenderOptions& options,
            YuvImage& out) {
  validate(lf.geometry);
  validate(lf.geometry, viewer);
  check_images(lf);
  out.reshape(viewer.width, viewer.height, out.subsampling);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  const detail::ChunkLoops& loops = detail::chunk_loops(options.scheme);
  const detail::Sources src = detail::sources(lf);
  // Bands of whole row pairs, so that no two threads write one 4:2:0 chroma row.
  const int pairs = (viewer.height + 1) / 2;
  const int threads = std::clamp(options.threads, 1, std::max(1, viewer.height / 16));
  const auto first_row = [&](int i) { return std::min(viewer.height, 2 * (pairs * i / threads)); };
  std::vector<std::jthread> workers;
  for (int i = 1; i < threads; ++i) {
    workers.emplace_back([&, i] {
      render_rows(loops, src, plan, options.background, first_row(i), first_row(i + 1), out);
    });
  }
  render_rows(loops, src, plan, options.background, 0, first_row(1), out);
}

void render(const LightFieldView& lf, const Viewer& viewer, const RenderOptions& options,
            Image& out) {
  validate(lf.geometry);
  validate(lf.geometry, viewer);
  check_images(lf);
  if (out.width != viewer.width || out.height != viewer.height)
    out = Image(viewer.width, viewer.height);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  const detail::ChunkLoops& loops = detail::chunk_loops(options.scheme);
  const detail::Sources src = detail::sources(lf);
  const int threads = std::clamp(options.threads, 1, std::max(1, viewer.height / 16));
  std::vector<std::jthread> workers;
  for (int i = 1; i < threads; ++i) {
    workers.emplace_back([&, i] {
      render_rows(loops, src, plan, options.background, viewer.height * i / threads,
                  viewer.height * (i + 1) / threads, out);
    });
  }
  render_rows(loops, src, plan, options.background, 0, viewer.height / threads, out);
}

}  // namespace lf
