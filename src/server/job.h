// Internal to src/server: a job for a loop's work queue, a `void()` callable held inside the Job
// itself. std::function keeps a capture as large as a render's on the heap, one allocation per
// request; a Job never allocates, and a callable that does not fit is a compile-time error.
#pragma once

#include <cstddef>
#include <new>
#include <type_traits>
#include <utility>

namespace lf::server {

class Job {
 public:
  // Room for the largest job the handlers queue (a render's request, viewer and connection).
  static constexpr std::size_t kCapacity = 384;

  Job() = default;
  template <class F>
  requires(!std::is_same_v<std::decay_t<F>, Job> && std::is_invocable_v<std::decay_t<F>&>)
      Job(F&& f) {  // implicit, as std::function's: post_work([...] { ... })
    using Callable = std::decay_t<F>;
    static_assert(sizeof(Callable) <= kCapacity, "the job's captures do not fit: raise kCapacity");
    static_assert(alignof(Callable) <= alignof(std::max_align_t));
    static_assert(std::is_nothrow_move_constructible_v<Callable>);
    ::new (static_cast<void*>(storage_)) Callable(std::forward<F>(f));
    ops_ = &kOps<Callable>;
  }
  Job(Job&& other) noexcept { take(other); }
  Job& operator=(Job&& other) noexcept {
    if (this != &other) {
      reset();
      take(other);
    }
    return *this;
  }
  Job(const Job&) = delete;
  Job& operator=(const Job&) = delete;
  ~Job() { reset(); }

  explicit operator bool() const { return ops_ != nullptr; }
  void operator()() { ops_->call(storage_); }

 private:
  struct Ops {
    void (*call)(void* callable);
    void (*move_to)(void* from, void* to) noexcept;  // and destroys `from`
    void (*destroy)(void* callable) noexcept;
  };
  template <class Callable>
  static constexpr Ops kOps{
      [](void* c) { (*static_cast<Callable*>(c))(); },
      [](void* from, void* to) noexcept {
        ::new (to) Callable(std::move(*static_cast<Callable*>(from)));
        static_cast<Callable*>(from)->~Callable();
      },
      [](void* c) noexcept { static_cast<Callable*>(c)->~Callable(); },
  };

  void take(Job& other) noexcept {
    if (other.ops_ == nullptr) return;
    other.ops_->move_to(other.storage_, storage_);
    ops_ = std::exchange(other.ops_, nullptr);
  }
  void reset() noexcept {
    if (ops_ != nullptr) std::exchange(ops_, nullptr)->destroy(storage_);
  }

  alignas(std::max_align_t) unsigned char storage_[kCapacity];
  const Ops* ops_ = nullptr;
};

}  // namespace lf::server
