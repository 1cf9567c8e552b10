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
#include "render/depth_kernel.h"
#include "render/depth_map.h"
#include "render/kernel.h"
#include "render/loops.h"
#include "render/ycc.h"

namespace lf {
namespace {

// Everything one frame's rows are rendered from: the plan, and the loops and sources of its
// scheme (a plane scheme's chunk loops, or the depth-corrected loop and the disparity maps).
struct FrameRows {
  const detail::FramePlan& plan;
  Scheme scheme;
  Rgb8 background;
  detail::Sources src;
  const detail::ChunkLoops* loops = nullptr;  // plane schemes
  detail::RenderDepthChunkFunction depth_loop = nullptr;
  detail::DepthSources depth{};

  // Per thread.
  struct Scratch {
    detail::ChunkTaps taps;
    detail::DepthChunk depth;
  };

  FrameRows(const LightFieldView& lf, const detail::FramePlan& frame_plan,
            const RenderOptions& options)
      : plan(frame_plan),
        scheme(options.scheme),
        background(options.background),
        src(detail::sources(lf)) {
    if (needs_depth(scheme)) {
      depth_loop = detail::depth_chunk_loop();
      depth = {lf.disparities.data(), lf.geometry.image_width,
               static_cast<float>(row_disparity_ratio(lf.geometry))};
    } else {
      loops = &detail::chunk_loops(scheme);
    }
  }

  // Row y of the frame into `row`.
  void render_row(int y, Scratch& scratch, std::uint8_t* row) const {
    const detail::RowForms forms = detail::row_forms(plan, y, loops ? loops->scheme : scheme);
    for (int x0 = 0; x0 < plan.width; x0 += detail::kChunk) {
      const int n = std::min(detail::kChunk, plan.width - x0);
      if (loops != nullptr) {
        loops->render(plan, forms, x0, n, scratch.taps, src, background, row + 3 * x0);
      } else {
        depth_loop(plan, forms, x0, n, scratch.depth, src, depth, background, row + 3 * x0);
      }
    }
  }

  void render_rows(int y_begin, int y_end, Image& out) const {
    Scratch scratch;
    for (int y = y_begin; y < y_end; ++y) render_row(y, scratch, out.row(y));
  }

  void render_rows(int y_begin, int y_end, YuvImage& out) const {
    Scratch scratch;
    detail::render_ycc_rows(
        detail::ycc_loops(), y_begin, y_end,
        [&](int y, std::uint8_t* row) { render_row(y, scratch, row); }, out);
  }
};

void check_images(const LightFieldView& lf, Scheme scheme) {
  if (lf.images.size() != static_cast<std::size_t>(lf.geometry.camera_count())) {
    throw Error("light field has " + std::to_string(lf.images.size()) + " images, geometry needs " +
                std::to_string(lf.geometry.camera_count()));
  }
  check_depth(lf, scheme);
}

}  // namespace

void render(const LightFieldView& lf, const Viewer& viewer, const RenderOptions& options,
            YuvImage& out) {
  validate(lf.geometry);
  validate(lf.geometry, viewer);
  check_images(lf, options.scheme);
  out.reshape(viewer.width, viewer.height, out.subsampling);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  const FrameRows rows(lf, plan, options);
  // Bands of whole row pairs, so that no two threads write one 4:2:0 chroma row.
  const int pairs = (viewer.height + 1) / 2;
  const int threads = std::clamp(options.threads, 1, std::max(1, viewer.height / 16));
  const auto first_row = [&](int i) { return std::min(viewer.height, 2 * (pairs * i / threads)); };
  std::vector<std::jthread> workers;
  for (int i = 1; i < threads; ++i) {
    workers.emplace_back([&, i] { rows.render_rows(first_row(i), first_row(i + 1), out); });
  }
  rows.render_rows(0, first_row(1), out);
}

void render(const LightFieldView& lf, const Viewer& viewer, const RenderOptions& options,
            Image& out) {
  validate(lf.geometry);
  validate(lf.geometry, viewer);
  check_images(lf, options.scheme);
  if (out.width != viewer.width || out.height != viewer.height)
    out = Image(viewer.width, viewer.height);
  const detail::FramePlan plan = detail::make_frame_plan(lf.geometry, viewer);
  const FrameRows rows(lf, plan, options);
  const int threads = std::clamp(options.threads, 1, std::max(1, viewer.height / 16));
  std::vector<std::jthread> workers;
  for (int i = 1; i < threads; ++i) {
    workers.emplace_back([&, i] {
      rows.render_rows(viewer.height * i / threads, viewer.height * (i + 1) / threads, out);
    });
  }
  rows.render_rows(0, viewer.height / threads, out);
}

}  // namespace lf
