#include "lfbench/metrics.h"

#include <chrono>
#include <cstring>
#include <memory>
#include <vector>

#include "common/error.h"

namespace lf::bench {

double megapixels_per_second(std::uint64_t pixels, double ms) {
  return static_cast<double>(pixels) / (ms * 1e3);
}

std::uint64_t frame_bytes(const FrameCost& cost) {
  return 3 * cost.pixels + 3 * cost.samples;
}

double gigabytes_per_second(double bytes, double ms) {
  return bytes / (ms * 1e6);
}

double speedup(double reference_ms, double fast_ms) {
  return reference_ms / fast_ms;
}

Summary memcpy_bandwidth(std::size_t bytes, int repeats) {
  if (bytes == 0 || repeats < 1)
    throw Error("memcpy bandwidth needs a non-empty buffer and at least one copy");
  // Not std::vector: its value-initialisation would touch the pages before the warm-up does.
  const std::unique_ptr<char[]> from(new char[bytes]);
  const std::unique_ptr<char[]> to(new char[bytes]);
  std::memset(from.get(), 1, bytes);
  std::memcpy(to.get(), from.get(), bytes);
  std::vector<double> rates;
  for (int i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    std::memcpy(to.get(), from.get(), bytes);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    // Keep the copy observable so it is not optimised away.
    if (to[i % bytes] != 1) throw Error("memcpy bandwidth: the copy went wrong");
    rates.push_back(gigabytes_per_second(2.0 * static_cast<double>(bytes), ms));
  }
  return summarize(rates);
}

}  // namespace lf::bench
