#include "lfbench/metrics.h"

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("throughput, bytes moved, bandwidth and speed-up by hand") {
  // 512 x 512 pixels in 2 ms: 262,144 / 2,000 us = 131.072 Mpixel/s.
  CHECK(bench::megapixels_per_second(512 * 512, 2.0) == doctest::Approx(131.072));
  // 100 output pixels (300 bytes written) and 320 samples read (960 bytes).
  FrameCost cost;
  cost.pixels = 100;
  cost.covered = 80;
  cost.samples = 320;
  CHECK(bench::frame_bytes(cost) == 1260);
  // 3.93 MB in 0.5 ms: 7.86 GB/s.
  CHECK(bench::gigabytes_per_second(3.93e6, 0.5) == doctest::Approx(7.86));
  CHECK(bench::speedup(15.0, 0.5) == doctest::Approx(30.0));
}

TEST_CASE("memcpy bandwidth counts each copy's bytes read and written") {
  const Summary s = bench::memcpy_bandwidth(1 << 20, 3);
  CHECK(s.count == 3);
  CHECK(s.min > 0);
  CHECK(s.min <= s.median);
  CHECK(s.median <= s.max);
  CHECK_THROWS_AS(bench::memcpy_bandwidth(0, 3), Error);
}

}  // namespace
}  // namespace lf
