#include "server/loop.h"

#include <spdlog/spdlog.h>

#include <boost/asio/post.hpp>

namespace lf::server {

void Loop::post_work(std::function<void()> job) {
  work_.push_back(std::move(job));
  if (!scheduled_) {
    scheduled_ = true;
    boost::asio::post(io_, [this] { run_one(); });
  }
}

void Loop::run_one() {
  std::function<void()> job = std::move(work_.front());
  work_.pop_front();
  try {
    job();
  } catch (const std::exception& e) {
    spdlog::error("loop {}: a job failed: {}", index_, e.what());
  }
  if (work_.empty()) {
    scheduled_ = false;
  } else {
    boost::asio::post(io_, [this] { run_one(); });
  }
}

std::vector<std::uint8_t> Loop::take_buffer() {
  if (buffers_.empty()) return {};
  std::vector<std::uint8_t> b = std::move(buffers_.back());
  buffers_.pop_back();
  b.clear();
  return b;
}

void Loop::give_buffer(std::vector<std::uint8_t> buffer) {
  // Keep a few, and not huge ones forever.
  if (buffers_.size() < 16 && buffer.capacity() <= (64u << 20)) buffers_.push_back(std::move(buffer));
}

}  // namespace lf::server
