// Internal to src/server: a remote frame rendered the way its request wants it sent (raw pixels
// or JPEG, into the loop's pooled buffers), from the loop's cache of the light field, with its
// FRAME timings and the loop's counters. RENDER's handler and rooms both render through it.
#pragma once

#include <chrono>
#include <cstdint>
#include <vector>

#include "codec/jpeg.h"
#include "convert/convert.h"
#include "protocol/messages.h"
#include "render/geometry.h"
#include "render/render.h"
#include "server/loop.h"

namespace lf {
class Dataset;
}

namespace lf::server {

// One frame to render: the catalog index of its dataset, its view and how it is sent.
struct FrameJob {
  int dataset = 0;
  Viewer viewer;
  Scheme scheme = Scheme::kUVBilinear;
  convert::FrameFormat format;
  bool checksum = false;                          // FRAME.crc32 computed
  std::chrono::steady_clock::time_point arrival;  // when it was asked for: its queued time
};

struct RenderedFrame {
  std::vector<std::uint8_t> body;  // raw RGB8 or JPEG: a buffer of the loop's pool
  protocol::Frame reply;           // its FRAME, whose data is body
  std::uint64_t served_us = 0;     // from the start of its work to the end of its encoding
};

RenderedFrame render_frame_for(Loop& loop, const Dataset& dataset, const FrameJob& job,
                               JpegDct dct);

// The loop's cache hits and misses from a point on, added to its counters.
struct CacheCounts {
  std::uint64_t hits, misses;
};
inline CacheCounts counts_of(const ImageCache& cache) {
  return {cache.hits(), cache.misses()};
}
inline void count_cache(Loop& loop, const CacheCounts& before) {
  loop.stats().add(loop.stats().cache_hits, loop.cache().hits() - before.hits);
  loop.stats().add(loop.stats().cache_misses, loop.cache().misses() - before.misses);
}

}  // namespace lf::server
