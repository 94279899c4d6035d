#include "pchekov/context.h"

#include <algorithm>
#include <limits>

#include "pchekov/error.h"

namespace pchekov {

namespace {
constexpr double kNoDeadline = 1e8;  // seconds (three years): no deadline
}  // namespace

Termination Termination::After(double seconds) {
  Termination t;
  if (seconds < kNoDeadline) {
    t.deadline_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                     std::chrono::duration<double>(std::max(seconds, 0.0)));
  }
  return t;
}

Termination Termination::Or(const Cancellation& cancellation) const {
  Termination t = *this;
  t.cancellation_ = std::make_shared<const Cancellation>(cancellation);
  return t;
}

Termination Termination::Within(double seconds) const {
  Termination t = After(seconds);
  t.deadline_ = std::min(t.deadline_, deadline_);
  t.cancellation_ = cancellation_;
  return t;
}

Termination Termination::WithoutDeadline() const {
  Termination t;
  t.cancellation_ = cancellation_;
  return t;
}

double Termination::seconds_left() const {
  if (cancelled()) return 0;
  if (deadline_ == Clock::time_point::max()) return std::numeric_limits<double>::infinity();
  return std::max(0.0, std::chrono::duration<double>(deadline_ - Clock::now()).count());
}

void Termination::Check(const std::string& caller) const {
  if (cancelled()) throw Stopped(caller + ": cancelled");
  if (Reached()) throw Stopped(caller + ": time limit reached");
}

}  // namespace pchekov
