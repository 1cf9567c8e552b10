#include "common/stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "common/error.h"

namespace lf {
namespace {

double sorted_percentile(const std::vector<double>& sorted, double p) {
  const double h = static_cast<double>(sorted.size() - 1) * p / 100.0;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

}  // namespace

double percentile(std::vector<double> values, double p) {
  if (values.empty()) throw Error("percentile of an empty sample");
  if (!(p >= 0 && p <= 100))
    throw Error("percentile " + std::to_string(p) + " is outside [0, 100]");
  std::sort(values.begin(), values.end());
  return sorted_percentile(values, p);
}

Summary summarize(std::vector<double> values) {
  if (values.empty()) throw Error("summary of an empty sample");
  std::sort(values.begin(), values.end());
  Summary s;
  s.count = values.size();
  s.min = values.front();
  s.max = values.back();
  s.median = sorted_percentile(values, 50);
  s.p95 = sorted_percentile(values, 95);
  s.mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
  return s;
}

}  // namespace lf
