// Order statistics and JSON helpers shared by the benchmarks (tools/bench/) and `roadmap --compare`.
#pragma once

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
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

// x as a JSON number, or null when it is NaN (an empty statistic)
inline nlohmann::json Number(double x) {
  return std::isnan(x) ? nlohmann::json() : nlohmann::json(x);
}

}  // namespace pchekov::cli
