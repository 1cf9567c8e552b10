// Internal to src/server: one event loop (a single-threaded io_context) with what its sessions
// share without locks: a FIFO of CPU work (renders, transcodes) run one job at a time between
// I/O handlers, its side of the shared decoded-tile store, a JPEG codec, reply buffers, and
// counters that other threads read (relaxed atomics).
#pragma once

#include <array>
#include <atomic>
#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <unordered_set>
#include <utility>
#include <vector>

#include "codec/jpeg.h"
#include "common/histogram.h"
#include "render/footprint.h"
#include "server/fifo.h"
#include "server/image_cache.h"
#include "server/job.h"

namespace lf::server {

class Connection;
class HttpSessionBase;

// Memory for the operation that posts a loop's turn (Loop::schedule); one turn is posted at a
// time, so one block serves them all (see TurnAllocator in loop.cpp).
struct TurnBlock {
  alignas(std::max_align_t) unsigned char bytes[64];
  bool busy = false;
};

// Byte buffers kept for reuse: at most max_kept of them, and none whose capacity exceeds
// max_capacity (the odd large one is freed, not kept forever).
class BufferPool {
 public:
  BufferPool(std::size_t max_kept, std::size_t max_capacity)
      : max_kept_(max_kept), max_capacity_(max_capacity) {}

  std::vector<std::uint8_t> take();  // empty, with a kept one's capacity if there is one
  void give(std::vector<std::uint8_t> buffer);

 private:
  std::size_t max_kept_;
  std::size_t max_capacity_;
  std::vector<std::vector<std::uint8_t>> kept_;
};

struct LoopStats {
  std::atomic<std::uint32_t> connections_open{0};
  std::atomic<std::uint64_t> connections_total{0};
  std::atomic<std::uint64_t> requests{0};
  std::atomic<std::uint64_t> errors{0};
  std::atomic<std::uint64_t> renders{0};
  std::atomic<std::uint64_t> spoiled_frames{0};  // spoilable renders superseded, not rendered
  std::atomic<std::uint64_t> room_spoiled{0};    // room updates replaced before being written
  std::atomic<std::uint64_t> image_parts{0};
  std::atomic<std::uint64_t> bytes_in{0};
  std::atomic<std::uint64_t> bytes_out{0};
  std::atomic<std::uint64_t> cache_hits{0};
  std::atomic<std::uint64_t> cache_misses{0};
  // By the request's message type (its wire number, below 32), and by error code.
  std::array<std::atomic<std::uint64_t>, 32> requests_by_type{};
  std::array<std::atomic<std::uint64_t>, 32> errors_by_code{};
  std::atomic<std::uint64_t> http_requests{0};
  std::atomic<std::uint64_t> http_bytes_out{0};
  AtomicLogHistogram queue_us;
  AtomicLogHistogram render_us;  // a render job: footprint, decoding, blend and encode
  AtomicLogHistogram encode_us;  // the JPEG encode of a remote frame alone

  void add(std::atomic<std::uint64_t>& counter, std::uint64_t n = 1) {
    counter.fetch_add(n, std::memory_order_relaxed);
  }
};

class Loop {
 public:
  // `store`: the server's decoded tiles, in which this loop is reader `index`.
  Loop(int index, TileStore& store) : index_(index), cache_(store, index) {}

  int index() const { return index_; }
  boost::asio::io_context& io() { return io_; }
  ImageCache& cache() { return cache_; }
  JpegCodec& codec() { return codec_; }
  LoopStats& stats() { return stats_; }
  std::unordered_set<Connection*>& connections() { return connections_; }
  std::unordered_set<HttpSessionBase*>& http_sessions() { return http_sessions_; }

  // Queues a job behind those already queued on this loop; jobs run in order, one per turn of
  // the loop, so reads and writes of other connections proceed between them.
  void post_work(Job job);
  std::size_t queued_work() const { return work_.size(); }

  // Builds the whole of a light field the cache holds whole, if no loop has claimed it yet: a
  // few tiles per turn of the loop when no job is queued, or after every few jobs when one is
  // (so requests never wait behind more than one slice).
  void complete_in_background(int dataset_id, const Dataset& dataset);

  // Reply buffers, reused so that steady-state serving allocates nothing in the server's own
  // code (test_alloc counts it): bodies (frames, decoded images), and heads (a frame's header and
  // fixed fields, or a whole small frame).
  std::vector<std::uint8_t> take_buffer() { return buffers_.take(); }
  void give_buffer(std::vector<std::uint8_t> buffer) { buffers_.give(std::move(buffer)); }
  std::vector<std::uint8_t> take_head() { return heads_.take(); }
  void give_head(std::vector<std::uint8_t> head) { heads_.give(std::move(head)); }

  // The footprint of the frame being rendered, its storage reused from frame to frame.
  Footprint& frame_footprint() { return frame_footprint_; }

 private:
  struct Turn;  // the handler schedule() posts
  void schedule();
  void run_one();

  int index_;
  TurnBlock turn_block_;  // before io_, which may free a pending turn's operation when destroyed
  boost::asio::io_context io_{1};
  ImageCache cache_;
  JpegCodec codec_;
  LoopStats stats_;
  std::unordered_set<Connection*> connections_;
  std::unordered_set<HttpSessionBase*> http_sessions_;
  Fifo<Job> work_;
  // Background work, run only when work_ is empty: each call does a slice, true when finished.
  std::deque<std::function<bool()>> idle_;
  int jobs_since_slice_ = 0;  // jobs run since the last slice of background work
  bool scheduled_ = false;
  BufferPool buffers_{16, std::size_t{64} << 20};  // a few, and not huge ones forever
  // As many heads as a busy loop has replies queued (a dataset stream queues up to half of
  // max_queued_bytes of tiles), but not the odd large one (a dataset list, an error).
  BufferPool heads_{8192, 4096};
  Footprint frame_footprint_;
};

inline std::uint64_t micros_between(std::chrono::steady_clock::time_point a,
                                    std::chrono::steady_clock::time_point b) {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(b - a).count());
}

}  // namespace lf::server
