#include "common/stats.h"

#include "common/error.h"
#include "testing/testing.h"

namespace lf {
namespace {

TEST_CASE("percentiles interpolate between the closest ranks") {
  // Sorted 1, 2, 3, 4, 10: the median is 3; the 95th lies at rank 0.95 * 4 = 3.8, between 4 and 10:
  // 4 + 0.8 * 6 = 8.8; the 25th at rank 1: 2.
  const std::vector<double> v = {10, 3, 1, 4, 2};
  CHECK(percentile(v, 50) == 3);
  CHECK(percentile(v, 95) == doctest::Approx(8.8));
  CHECK(percentile(v, 25) == 2);
  CHECK(percentile(v, 0) == 1);
  CHECK(percentile(v, 100) == 10);
  CHECK(percentile({7}, 95) == 7);
  CHECK(percentile({1, 2}, 50) == 1.5);
  CHECK_THROWS_WITH_AS(percentile({}, 50), "percentile of an empty sample", Error);
  CHECK_THROWS_WITH_AS(percentile(v, 101), doctest::Contains("outside [0, 100]"), Error);
}

TEST_CASE("a summary: count, extremes, median, 95th percentile, mean") {
  const Summary s = summarize({4, 1, 3, 2});
  CHECK(s.count == 4);
  CHECK(s.min == 1);
  CHECK(s.max == 4);
  CHECK(s.median == 2.5);
  CHECK(s.p95 == doctest::Approx(3.85));  // rank 2.85: 3 + 0.85
  CHECK(s.mean == 2.5);
  CHECK_THROWS_AS(summarize({}), Error);
}

}  // namespace
}  // namespace lf
