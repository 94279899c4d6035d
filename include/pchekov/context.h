// How a long call runs, apart from what it computes: when it stops and on how many threads.
// The termination is modelled on OMPL's PlannerTerminationCondition.
#pragma once

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <utility>

namespace pchekov {

// A stop request shared by its copies: Request() on any copy, from any thread, is seen by all.
class Cancellation {
 public:
  Cancellation() : requested_(std::make_shared<std::atomic<bool>>(false)) {}
  void Request() const { requested_->store(true); }
  bool requested() const { return requested_->load(std::memory_order_relaxed); }

 private:
  std::shared_ptr<std::atomic<bool>> requested_;
};

// When a long call gives up: at a wall-clock deadline or when its cancellation is requested,
// whichever comes first. The default never stops. Cheap to copy and to test; thread-safe.
class Termination {
 public:
  Termination() = default;
  // A deadline `seconds` from now (infinite or huge: none).
  static Termination After(double seconds);
  // This termination, also reached when `cancellation` is requested.
  Termination Or(const Cancellation& cancellation) const;
  // The sooner of this deadline and one `seconds` from now; the same cancellation.
  Termination Within(double seconds) const;
  // The same cancellation, no deadline: for work that must finish once begun.
  Termination WithoutDeadline() const;

  bool Reached() const { return cancelled() || Clock::now() >= deadline_; }
  bool cancelled() const { return cancellation_ && cancellation_->requested(); }
  double seconds_left() const;  // +inf without a deadline, 0 once reached

  // Throws pchekov::Stopped ("caller: cancelled" or "caller: time limit reached") when reached.
  void Check(const std::string& caller) const;

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point deadline_ = Clock::time_point::max();
  std::shared_ptr<const Cancellation> cancellation_;
};

// What every long call (planning, risk estimation, execution, validation, the experiment) takes
// last. Results never depend on the thread count. A planner that reaches `stop` returns its
// time-limit status; a call without a partial answer throws pchekov::Stopped.
struct Context {
  Context(int threads = 0, Termination stop = {}) : threads(threads), stop(std::move(stop)) {}
  int threads;       // worker threads; 0 = the hardware's concurrency
  Termination stop;  // when to give up
};

}  // namespace pchekov
