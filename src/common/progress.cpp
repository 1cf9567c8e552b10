#include "common/progress.h"

#include <unistd.h>

#include <cstdio>

namespace lf {

Progress::Progress(std::string label, std::uint64_t total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() {
  finish();
}

void Progress::advance(std::uint64_t n) {
  const std::uint64_t done = done_.fetch_add(n, std::memory_order_relaxed) + n;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  const auto interval = tty_ ? std::chrono::milliseconds(100) : std::chrono::milliseconds(5000);
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_ || now - last_draw_ < interval) return;
  last_draw_ = now;
  draw(done, false);
}

void Progress::finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (enabled_) draw(done_.load(), true);
}

void Progress::draw(std::uint64_t done, bool final) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double fraction =
      total_ > 0 ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
  const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  const double left = rate > 0 && done < total_ ? static_cast<double>(total_ - done) / rate : 0.0;
  char tail[128];
  if (final) {
    std::snprintf(tail, sizeof tail, "%llu/%llu in %.1f s", static_cast<unsigned long long>(done),
                  static_cast<unsigned long long>(total_), elapsed);
  } else {
    std::snprintf(tail, sizeof tail, "%llu/%llu  %.1f/s  %.0f s left",
                  static_cast<unsigned long long>(done), static_cast<unsigned long long>(total_),
                  rate, left);
  }
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth + 0.5);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "\r%s [%s] %3.0f%%  %s\033[K%s", label_.c_str(), bar.c_str(),
                 fraction * 100, tail, final ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s: %3.0f%%  %s\n", label_.c_str(), fraction * 100, tail);
  }
  std::fflush(stderr);
}

}  // namespace lf
