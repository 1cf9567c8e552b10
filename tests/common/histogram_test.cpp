// The log-bucketed histogram's percentile rule, pinned: which sample's rank a percentile reads,
// and what value of its bucket it reports.
#include "common/histogram.h"

#include <doctest/doctest.h>

namespace lf {
namespace {

TEST_CASE("a percentile reads the sample of rank floor(q (n - 1)) + 1, not the nearest rank") {
  LogHistogram h;
  for (std::uint64_t v = 1; v <= 10; ++v) h.record(v);  // exact buckets below 64
  CHECK(h.percentile(0.0) == 1);
  CHECK(h.percentile(0.25) == 3);  // rank floor(2.25) + 1 = 3
  CHECK(h.percentile(0.5) == 5);   // rank floor(4.5) + 1 = 5 (not the 5.5 of interpolation)
  CHECK(h.percentile(0.9) == 9);   // rank floor(8.1) + 1 = 9
  CHECK(h.percentile(0.95) == 9);  // rank floor(8.55) + 1 = 9; the nearest rank would be 10
  CHECK(h.percentile(0.99) == 9);
  CHECK(h.percentile(1.0) == 10);
  CHECK(h.percentile(-1) == 1);  // q is clamped to 0..1
  CHECK(h.percentile(2) == 10);
  CHECK(LogHistogram().percentile(0.5) == 0);  // empty
}

TEST_CASE("a percentile is the middle of its sample's bucket, clamped to the observed range") {
  // From 512 to 1024 the buckets are 16 wide: 1000 is in [992, 1008) (middle 999), 1010 in
  // [1008, 1024) (middle 1015).
  LogHistogram h;
  h.record(1000);
  h.record(1010);
  CHECK(h.percentile(0) == 1000);  // 999, clamped to the minimum
  CHECK(h.percentile(1) == 1010);  // 1015, clamped to the maximum
  LogHistogram wide;
  for (int i = 0; i < 3; ++i) wide.record(993);
  wide.record(2000);
  CHECK(wide.percentile(0.5) == 999);  // rank 2 of 4: bucket [992, 1008), its middle
  CHECK(wide.max() == 2000);
}

}  // namespace
}  // namespace lf
