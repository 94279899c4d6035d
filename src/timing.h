// Wall-clock timing for the stages' reported seconds (private to the library).
#pragma once

#include <chrono>

namespace pchekov {

using Clock = std::chrono::steady_clock;

// Seconds elapsed since `start`.
inline double Since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Adds the seconds from its construction to its destruction to `total`.
class StageTimer {
 public:
  explicit StageTimer(double& total) : total_(total), start_(Clock::now()) {}
  ~StageTimer() { total_ += Since(start_); }
  StageTimer(const StageTimer&) = delete;
  StageTimer& operator=(const StageTimer&) = delete;

 private:
  double& total_;
  Clock::time_point start_;
};

}  // namespace pchekov
