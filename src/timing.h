// Wall-clock timing for the stages' reported seconds (private to the library).
#pragma once

#include <chrono>

namespace pchekov {

using Clock = std::chrono::steady_clock;

// Seconds elapsed since `start`.
inline double Since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace pchekov
