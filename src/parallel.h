// Private: the one parallel-for of the library. Work is handed out in index order, chunk by
// chunk, to a fixed set of threads; callers write results by index, so what they compute does
// not depend on the thread count or on which thread ran which index.
#pragma once

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace pchekov {
namespace internal {

// `requested` threads (0: the hardware's concurrency), clamped to [1, max(1, limit)].
inline int ThreadCount(int requested, long limit) {
  const long hardware = std::max(1u, std::thread::hardware_concurrency());
  const long wanted = requested > 0 ? requested : hardware;
  return static_cast<int>(std::clamp<long>(wanted, 1, std::max(1L, limit)));
}

// Calls body(state, i) for every i in [0, count) on `threads` threads (>= 1; the calling thread
// is one of them), each with its own state = make_state(), taking chunks of `chunk` indices in
// increasing order. The first exception stops the hand-out and is rethrown once every thread
// has stopped. `progress`, when given, is called on the calling thread with the number of
// finished indices, each time it has grown (so the caller may print from it).
template <typename MakeState, typename Body>
void ParallelFor(long count, int threads, long chunk, MakeState make_state, Body body,
                 const std::function<void(long done)>& progress = nullptr) {
  if (count <= 0) return;
  chunk = std::max(1L, chunk);
  const long chunks = (count + chunk - 1) / chunk;
  threads = static_cast<int>(std::clamp<long>(threads, 1, chunks));
  std::atomic<long> next{0};
  std::mutex mutex;
  std::condition_variable changed;
  long done = 0;
  int running = threads;
  std::exception_ptr failure;

  auto work = [&] {
    try {
      auto state = make_state();
      for (long c = next++; c < chunks; c = next++) {
        const long end = std::min(count, (c + 1) * chunk);
        for (long i = c * chunk; i < end; ++i) body(state, i);
        if (progress) {
          std::lock_guard<std::mutex> lock(mutex);
          done += end - c * chunk;
          changed.notify_one();
        }
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (!failure) failure = std::current_exception();
      next = chunks;
    }
    std::lock_guard<std::mutex> lock(mutex);
    --running;
    changed.notify_one();
  };

  std::vector<std::thread> pool;
  // with a progress callback every worker is a thread of its own and the caller reports
  const int own = progress ? 0 : 1;
  for (int t = own; t < threads; ++t) pool.emplace_back(work);
  if (own) work();
  if (progress) {
    long reported = 0;
    std::unique_lock<std::mutex> lock(mutex);
    while (running > 0 || done != reported) {
      changed.wait(lock, [&] { return done != reported || running == 0; });
      const long now = done;
      if (now != reported && !failure) {
        lock.unlock();
        try {
          progress(now);
        } catch (...) {  // a failing report stops the work like a failing body
          lock.lock();
          if (!failure) failure = std::current_exception();
          next = chunks;
          lock.unlock();
        }
        lock.lock();
      }
      reported = now;
    }
  }
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace internal
}  // namespace pchekov
