// Order statistics, timing and JSON helpers shared by the benchmarks (tools/bench/) and the
// roadmap command.
#pragma once

#include <algorithm>
#include <chrono>
#include <numeric>
#include <cmath>
#include <nlohmann/json.hpp>
#include <vector>

#include "pchekov/roadmap.h"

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

// wall-clock seconds since `start`
inline double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// connected components of the roadmap's graph
inline int RoadmapComponents(const Roadmap& roadmap) {
  std::vector<int> parent(roadmap.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  int components = roadmap.size();
  for (const auto& [a, b] : roadmap.edges()) {
    const int ra = find(a), rb = find(b);
    if (ra != rb) {
      parent[ra] = rb;
      --components;
    }
  }
  return components;
}

}  // namespace pchekov::cli
