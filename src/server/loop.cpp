#include "server/loop.h"

#include <spdlog/spdlog.h>

#include <boost/asio/post.hpp>
#include <cstddef>
#include <memory>

namespace lf::server {

namespace {

// The allocator of a loop's posted turn. Boost 1.74 Asio keeps one spare block of operation
// memory per thread; were the turn's post to take it, the socket's next read and write would
// miss it and allocate, twice per job. Handing the turn's operation the loop's own block (one
// turn is posted at a time, and Asio frees the operation before running its handler) leaves
// that cache to the socket. Should the block be busy or too small, std::allocator serves.
template <typename T>
struct TurnAllocator {
  using value_type = T;

  explicit TurnAllocator(TurnBlock* turn_block) noexcept : block(turn_block) {}
  template <typename U>
  TurnAllocator(const TurnAllocator<U>& other) noexcept : block(other.block) {}

  T* allocate(std::size_t n) {
    if (!block->busy && n * sizeof(T) <= sizeof(block->bytes) && alignof(T) <= alignof(TurnBlock)) {
      block->busy = true;
      return reinterpret_cast<T*>(block->bytes);
    }
    return std::allocator<T>().allocate(n);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (reinterpret_cast<unsigned char*>(p) == block->bytes) {
      block->busy = false;
    } else {
      std::allocator<T>().deallocate(p, n);
    }
  }

  template <typename U>
  bool operator==(const TurnAllocator<U>& other) const noexcept {
    return block == other.block;
  }

  TurnBlock* block;
};

}  // namespace

struct Loop::Turn {
  using allocator_type = TurnAllocator<void>;
  allocator_type get_allocator() const noexcept { return allocator_type(&loop->turn_block_); }
  void operator()() const { loop->run_one(); }

  Loop* loop;
};

void Loop::post_work(Job job) {
  work_.push_back(std::move(job));
  schedule();
}

void Loop::complete_in_background(int dataset_id, const Dataset& dataset) {
  if (!cache_.claim_whole(dataset_id)) return;
  // About a millisecond of decoding per slice.
  constexpr int kTilesPerSlice = 16;
  idle_.push_back([this, dataset_id, &dataset]() {
    const std::uint64_t misses = cache_.misses();
    bool done = true;
    try {
      done = cache_.build_more(dataset_id, codec_, kTilesPerSlice);
    } catch (const std::exception& e) {
      // Frames that need the tile get the error themselves; the background gives up, and the
      // dataset is rendered by footprint.
      spdlog::error("loop {}: decoding {} in the background failed: {}", index_, dataset.name(),
                    e.what());
    }
    stats_.add(stats_.cache_misses, cache_.misses() - misses);
    return done;
  });
  schedule();
}

void Loop::schedule() {
  if (scheduled_) return;
  scheduled_ = true;
  boost::asio::post(io_, Turn{this});
}

void Loop::run_one() {
  scheduled_ = false;
  // Background work when no job is queued, and otherwise after every kJobsPerSlice jobs: a loop
  // that is never idle still builds the whole light field it claimed, and a request waits behind
  // at most one slice.
  constexpr int kJobsPerSlice = 8;
  if (!idle_.empty() && (work_.empty() || jobs_since_slice_ >= kJobsPerSlice)) {
    jobs_since_slice_ = 0;
    if (idle_.front()()) idle_.pop_front();
  } else if (!work_.empty()) {
    ++jobs_since_slice_;
    Job job = std::move(work_.front());
    work_.pop_front();
    try {
      job();
    } catch (const std::exception& e) {
      spdlog::error("loop {}: a job failed: {}", index_, e.what());
    }
  }
  // Between jobs the loop holds no decoded tile: its quiescent state (tile_store.h).
  cache_.end_job();
  if (!work_.empty() || !idle_.empty()) schedule();
}

std::vector<std::uint8_t> BufferPool::take() {
  if (kept_.empty()) return {};
  std::vector<std::uint8_t> buffer = std::move(kept_.back());
  kept_.pop_back();
  buffer.clear();
  return buffer;
}

void BufferPool::give(std::vector<std::uint8_t> buffer) {
  if (kept_.size() < max_kept_ && buffer.capacity() <= max_capacity_) {
    kept_.push_back(std::move(buffer));
  }
}

}  // namespace lf::server
