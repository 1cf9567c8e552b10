#include "server/frame_render.h"

#include "common/crc32.h"
#include "common/error.h"
#include "common/yuv_image.h"
#include "dataset/dataset.h"
#include "render/footprint.h"

namespace lf::server {
namespace {

namespace proto = protocol;
using Clock = std::chrono::steady_clock;

// The light field a frame reads, whole or its footprint's tiles (valid until the job ends), and
// how long finding it took.
struct FrameSources {
  const LightFieldView* whole = nullptr;
  const TiledLightFieldView* tiles = nullptr;
  Clock::time_point footprint_done, cache_done;
};

// A light field the cache holds whole and complete needs no footprint: the frame may read any
// image. Until it is complete, frames take their footprints and the rest is decoded between
// requests.
FrameSources frame_sources(Loop& loop, const FrameJob& job, const Dataset& ds) {
  ImageCache& cache = loop.cache();
  const bool holds_whole = cache.holds_whole(job.dataset, ds);
  const bool whole = holds_whole && cache.complete(job.dataset, ds);
  Footprint& footprint = loop.frame_footprint();
  if (!whole) {
    // (The handlers let a depth-corrected frame through only once its dataset is held whole.)
    if (needs_depth(job.scheme))
      throw Error(to_string(job.scheme) + " frames need " + ds.name() + " held whole");
    compute_footprint(ds.geometry(), job.viewer, job.scheme, ds.tile_grid().tile_size(), footprint);
  }
  FrameSources sources;
  sources.footprint_done = Clock::now();
  const CacheCounts before = counts_of(cache);
  if (whole) {
    // (The handlers let a depth-corrected frame through only once its disparity maps are built.)
    sources.whole =
        needs_depth(job.scheme) ? &cache.depth_view(job.dataset) : &cache.whole(job.dataset, ds);
  } else {
    sources.tiles = &cache.view(job.dataset, ds, footprint, loop.codec());
  }
  if (holds_whole && !whole) loop.complete_in_background(job.dataset, ds);
  count_cache(loop, before);
  sources.cache_done = Clock::now();
  return sources;
}

// The frame rendered as the request wants it sent, into pooled buffers: raw RGB8 pixels; or for
// JPEG, YCbCr planes (render.h: the colour conversion done by the renderer while each row band is
// in cache) compressed by TurboJPEG's YUV interface: the JPEG of the RGB8 pixels without the
// encoder's colour conversion (common/yuv_image.h). Returns the body; `render_done` is when the
// pixels or planes were finished.
template <class Sources>
std::vector<std::uint8_t> render_frame_pixels(Loop& loop, const FrameJob& job,
                                              const Sources& sources, const RenderOptions& options,
                                              JpegDct dct, Clock::time_point& render_done) {
  if (job.format.encoding != proto::ImageEncoding::kJpeg) {
    Image frame;
    frame.width = job.viewer.width;
    frame.height = job.viewer.height;
    frame.pixels = loop.take_buffer();
    frame.pixels.resize(static_cast<std::size_t>(frame.width) * frame.height * 3);
    render(sources, job.viewer, options, frame);
    render_done = Clock::now();
    return std::move(frame.pixels);
  }
  YuvImage planes;
  planes.subsampling = convert::chroma_subsampling(job.format.subsampling);
  planes.data = loop.take_buffer();
  render(sources, job.viewer, options, planes);
  render_done = Clock::now();
  std::vector<std::uint8_t> body = loop.take_buffer();
  loop.codec().encode_yuv_into(planes, job.format.jpeg_quality, body, dct);
  loop.give_buffer(std::move(planes.data));
  return body;
}

}  // namespace

RenderedFrame render_frame_for(Loop& loop, const Dataset& ds, const FrameJob& job, JpegDct dct) {
  const auto start = Clock::now();
  const FrameSources sources = frame_sources(loop, job, ds);
  const RenderOptions options{job.scheme, ds.spec().background, 1};
  Clock::time_point render_done;
  RenderedFrame out;
  out.body = sources.whole != nullptr
                 ? render_frame_pixels(loop, job, *sources.whole, options, dct, render_done)
                 : render_frame_pixels(loop, job, *sources.tiles, options, dct, render_done);
  const auto encode_done = Clock::now();

  const auto us = [](Clock::time_point a, Clock::time_point b) {
    return static_cast<std::uint32_t>(micros_between(a, b));
  };
  out.reply = proto::Frame{
      .width = static_cast<std::uint16_t>(job.viewer.width),
      .height = static_cast<std::uint16_t>(job.viewer.height),
      .encoding = job.format.encoding,
      .queued_us = us(job.arrival, start),
      .cache_us = us(sources.footprint_done, sources.cache_done),
      .render_us = us(start, sources.footprint_done) + us(sources.cache_done, render_done),
      .encode_us = us(render_done, encode_done),
      .crc32 = job.checksum ? crc32(out.body) : 0u,
      .data = out.body,
  };
  out.served_us = micros_between(start, encode_done);
  loop.stats().add(loop.stats().renders);
  loop.stats().queue_us.record(out.reply.queued_us);
  loop.stats().render_us.record(out.served_us);
  if (job.format.encoding == proto::ImageEncoding::kJpeg)
    loop.stats().encode_us.record(out.reply.encode_us);
  return out;
}

}  // namespace lf::server
