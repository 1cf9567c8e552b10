// Order statistics of a sample of measurements (frame times, bandwidths), for reports that say
// what is typical (median), what is bad (95th percentile) and how far the sample spreads.
#pragma once

#include <cstddef>
#include <vector>

namespace lf {

// The p-th percentile (p in [0, 100]) with linear interpolation between the closest ranks: for
// sorted values x_0..x_{n-1}, position h = (n - 1) p / 100 gives x_floor(h) + (h - floor(h)) *
// (x_floor(h)+1 - x_floor(h)). The 50th is the usual median. Throws lf::Error for an empty sample
// or p outside [0, 100].
double percentile(std::vector<double> values, double p);

struct Summary {
  std::size_t count = 0;
  double min = 0, median = 0, p95 = 0, max = 0, mean = 0;
};

// Throws lf::Error for an empty sample.
Summary summarize(std::vector<double> values);

}  // namespace lf
