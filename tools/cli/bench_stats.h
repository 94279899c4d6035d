// Order statistics shared by the benchmarks.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

namespace pchekov::cli {

// median (mean of the middle two for an even count); NaN when empty
inline double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// nearest-rank 90th percentile; NaN when empty
inline double P90(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t rank = static_cast<size_t>(std::ceil(0.9 * v.size()));
  return v[std::max<size_t>(rank, 1) - 1];
}

}  // namespace pchekov::cli
