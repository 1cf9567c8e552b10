// Internal to src/server: a first-in first-out queue that keeps its storage. std::deque allocates
// a block whenever its back crosses into a new one and frees it when its front leaves it, so a
// queue in steady use allocates every few elements; this ring doubles when full and never
// shrinks, so once it has held its busiest moment's elements it allocates nothing.
#pragma once

#include <boost/circular_buffer.hpp>
#include <cstddef>
#include <utility>

namespace lf::server {

template <class T>
class Fifo {
 public:
  bool empty() const { return ring_.empty(); }
  std::size_t size() const { return ring_.size(); }
  T& front() { return ring_.front(); }
  const T& front() const { return ring_.front(); }
  auto begin() const { return ring_.begin(); }
  auto end() const { return ring_.end(); }

  void push_back(T value) {
    if (ring_.full()) ring_.set_capacity(ring_.capacity() == 0 ? 16 : 2 * ring_.capacity());
    ring_.push_back(std::move(value));
  }
  void pop_front() { ring_.pop_front(); }

 private:
  boost::circular_buffer<T> ring_;
};

}  // namespace lf::server
