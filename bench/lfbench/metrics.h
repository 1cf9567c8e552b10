// The benchmark's arithmetic: throughput, bandwidth and ratios, each defined once so that every
// table, the plot and docs/results.md mean the same thing by the same word.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/stats.h"
#include "render/frame_cost.h"

namespace lf::bench {

// Output pixels per second, in millions, for `pixels` rendered in `ms` milliseconds.
double megapixels_per_second(std::uint64_t pixels, double ms);

// The bytes a frame of the fast path must move: every output byte written (3 per pixel, the
// background included) plus every camera sample read (3 bytes each, cache hits included).
std::uint64_t frame_bytes(const FrameCost& cost);

// `bytes` moved in `ms` milliseconds, in GB/s (10^9 bytes per second).
double gigabytes_per_second(double bytes, double ms);

// How many times faster `fast_ms` is than `reference_ms`.
double speedup(double reference_ms, double fast_ms);

// Memory-copy bandwidth on the calling thread: std::memcpy of `bytes` between two buffers, timed
// `repeats` times after an untimed copy that also faults every page in. Each copy counts its bytes
// twice, read and written, as frame_bytes() counts both the kernel's reads and writes. The
// buffers should be far larger than the caches (256 MiB by default in lfbench).
Summary memcpy_bandwidth(std::size_t bytes, int repeats);

}  // namespace lf::bench
