#include "../src/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

namespace pchekov::internal {
namespace {

TEST(ParallelFor, VisitsEveryIndexOnceWhateverTheThreadAndChunkCounts) {
  for (int threads : {1, 2, 5}) {
    for (long chunk : {1L, 3L, 100L}) {
      std::vector<int> visits(97, 0);
      ParallelFor(97, threads, chunk, [] { return 0; },
                  [&](int&, long i) { ++visits[i]; });
      for (long i = 0; i < 97; ++i) EXPECT_EQ(visits[i], 1) << i << " " << threads << " " << chunk;
    }
  }
}

TEST(ParallelFor, GivesEachThreadItsOwnState) {
  std::vector<std::thread::id> owner(40);
  std::vector<const void*> state_of(40);
  ParallelFor(40, 2, 1, [] { return std::vector<int>(1); },
              [&](std::vector<int>& state, long i) {
                owner[i] = std::this_thread::get_id();
                state_of[i] = &state;
              });
  // indices that ran on the same thread saw the same state, and different threads different ones
  for (long i = 0; i < 40; ++i) {
    for (long j = 0; j < 40; ++j) EXPECT_EQ(owner[i] == owner[j], state_of[i] == state_of[j]);
  }
}

TEST(ParallelFor, ReportsProgressOnTheCallingThreadUpToTheCount) {
  const std::thread::id caller = std::this_thread::get_id();
  std::vector<long> reports;
  ParallelFor(25, 2, 4, [] { return 0; }, [](int&, long) {},
              [&](long done) {
                EXPECT_EQ(std::this_thread::get_id(), caller);
                reports.push_back(done);
              });
  ASSERT_FALSE(reports.empty());
  EXPECT_EQ(reports.back(), 25);
  for (size_t k = 1; k < reports.size(); ++k) EXPECT_GT(reports[k], reports[k - 1]);
}

TEST(ParallelFor, RethrowsTheFirstFailureAndStopsHandingOut) {
  std::atomic<long> ran{0};
  auto body = [&](int&, long i) {
    ++ran;
    if (i == 3) throw std::runtime_error("index 3 failed");
  };
  EXPECT_THROW(ParallelFor(1000, 2, 1, [] { return 0; }, body), std::runtime_error);
  // on one thread nothing after the failing index runs
  ran = 0;
  EXPECT_THROW(ParallelFor(1000, 1, 1, [] { return 0; }, body), std::runtime_error);
  EXPECT_EQ(ran.load(), 4);
  // a failing progress callback stops the work too
  EXPECT_THROW(ParallelFor(1000, 2, 1, [] { return 0; }, [](int&, long) {},
                           [](long) { throw std::runtime_error("report failed"); }),
               std::runtime_error);
}

TEST(ParallelFor, ThreadCountResolvesZeroAndClampsToTheWork) {
  EXPECT_GE(ThreadCount(0, 1000), 1);
  EXPECT_EQ(ThreadCount(8, 3), 3);
  EXPECT_EQ(ThreadCount(2, 0), 1);
  EXPECT_EQ(ThreadCount(-1, 10), ThreadCount(0, 10));
}

}  // namespace
}  // namespace pchekov::internal
