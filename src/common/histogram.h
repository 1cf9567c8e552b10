// A log-bucketed histogram of non-negative integers (latencies in microseconds): fixed memory,
// O(1) recording, percentiles within 1/32 (about 3%) of the true value, mergeable. The atomic
// variant lets one thread record while another reads (relaxed counters, no locks).
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cstdint>

namespace lf {

namespace detail {
inline constexpr int kHistogramSubBits = 5;
inline constexpr std::uint64_t kHistogramLinear = 1u
                                                  << (kHistogramSubBits + 1);  // exact below this
inline constexpr int kHistogramBuckets =
    static_cast<int>(kHistogramLinear) + (64 - kHistogramSubBits - 1) * (1 << kHistogramSubBits);

inline int histogram_bucket(std::uint64_t v) {
  if (v < kHistogramLinear) return static_cast<int>(v);
  const int e = 63 - std::countl_zero(v);  // v in [2^e, 2^(e+1))
  const auto sub =
      static_cast<int>((v >> (e - kHistogramSubBits)) & ((1u << kHistogramSubBits) - 1));
  return static_cast<int>(kHistogramLinear) +
         (e - kHistogramSubBits - 1) * (1 << kHistogramSubBits) + sub;
}

// The smallest value in a bucket and the bucket's width.
inline std::uint64_t histogram_bucket_low(int b) {
  if (b < static_cast<int>(kHistogramLinear)) return static_cast<std::uint64_t>(b);
  const int i = b - static_cast<int>(kHistogramLinear);
  const int e = i / (1 << kHistogramSubBits) + kHistogramSubBits + 1;
  const std::uint64_t sub = static_cast<std::uint64_t>(i % (1 << kHistogramSubBits));
  return (std::uint64_t{1} << e) + (sub << (e - kHistogramSubBits));
}
inline std::uint64_t histogram_bucket_width(int b) {
  if (b < static_cast<int>(kHistogramLinear)) return 1;
  const int e =
      (b - static_cast<int>(kHistogramLinear)) / (1 << kHistogramSubBits) + kHistogramSubBits + 1;
  return std::uint64_t{1} << (e - kHistogramSubBits);
}
}  // namespace detail

class LogHistogram {
 public:
  void record(std::uint64_t value) {
    ++counts_[static_cast<std::size_t>(detail::histogram_bucket(value))];
    ++count_;
    sum_ += value;
    max_ = std::max(max_, value);
    min_ = count_ == 1 ? value : std::min(min_, value);
  }
  void merge(const LogHistogram& other) {
    for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
    if (other.count_ > 0) {
      min_ = count_ == 0 ? other.min_ : std::min(min_, other.min_);
      max_ = std::max(max_, other.max_);
    }
    count_ += other.count_;
    sum_ += other.sum_;
  }
  std::uint64_t count() const { return count_; }
  std::uint64_t sum() const { return sum_; }
  // The samples below `bound`: exact when `bound` is a bucket's edge (every power of two is),
  // otherwise counting the whole bucket that holds `bound - 1`.
  std::uint64_t count_below(std::uint64_t bound) const {
    if (bound == 0) return 0;
    std::uint64_t n = 0;
    const int last = detail::histogram_bucket(bound - 1);
    for (int b = 0; b <= last; ++b) n += counts_[static_cast<std::size_t>(b)];
    return n;
  }
  std::uint64_t max() const { return max_; }
  std::uint64_t min() const { return min_; }
  double mean() const {
    return count_ == 0 ? 0.0 : static_cast<double>(sum_) / static_cast<double>(count_);
  }
  // The q-th quantile (q in 0..1, clamped), by this rank rule: of the n samples in ascending
  // order, the one of rank r = floor(q (n - 1)) + 1 (1-based; q = 0 is the minimum, q = 1 the
  // maximum, q = 0.5 of 10 samples the 5th, q = 0.95 of 10 the 9th, not the nearest rank's
  // 10th; no interpolation between ranks). The value reported is the middle of the bucket
  // holding that sample, low + (width - 1) / 2 (exact below 64, where buckets are one wide),
  // clamped to the observed minimum and maximum. 0 when empty.
  std::uint64_t percentile(double q) const {
    if (count_ == 0) return 0;
    const auto rank =
        static_cast<std::uint64_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(count_ - 1)) + 1;
    std::uint64_t seen = 0;
    for (int b = 0; b < detail::kHistogramBuckets; ++b) {
      seen += counts_[static_cast<std::size_t>(b)];
      if (seen >= rank) {
        const std::uint64_t mid =
            detail::histogram_bucket_low(b) + (detail::histogram_bucket_width(b) - 1) / 2;
        return std::clamp(mid, min_, max_);
      }
    }
    return max_;
  }

 private:
  friend class AtomicLogHistogram;
  std::array<std::uint64_t, detail::kHistogramBuckets> counts_{};
  std::uint64_t count_ = 0, sum_ = 0, max_ = 0, min_ = 0;
};

class AtomicLogHistogram {
 public:
  void record(std::uint64_t value) {
    counts_[static_cast<std::size_t>(detail::histogram_bucket(value))].fetch_add(
        1, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
    sum_.fetch_add(value, std::memory_order_relaxed);
    std::uint64_t seen = max_.load(std::memory_order_relaxed);
    while (value > seen && !max_.compare_exchange_weak(seen, value, std::memory_order_relaxed)) {
    }
  }
  LogHistogram snapshot() const {
    LogHistogram h;
    for (std::size_t i = 0; i < counts_.size(); ++i) {
      h.counts_[i] = counts_[i].load(std::memory_order_relaxed);
      h.count_ += h.counts_[i];
    }
    h.sum_ = sum_.load(std::memory_order_relaxed);
    h.max_ = max_.load(std::memory_order_relaxed);
    for (int b = 0; b < detail::kHistogramBuckets; ++b) {
      if (h.counts_[static_cast<std::size_t>(b)] > 0) {
        h.min_ = detail::histogram_bucket_low(b);
        break;
      }
    }
    return h;
  }

 private:
  std::array<std::atomic<std::uint64_t>, detail::kHistogramBuckets> counts_{};
  std::atomic<std::uint64_t> count_{0}, sum_{0}, max_{0};
};

}  // namespace lf
