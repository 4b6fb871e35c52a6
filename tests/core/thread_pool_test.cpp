#include "fgmcal/thread_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <set>
#include <thread>
#include <vector>

#include "../support/process_threads.h"
namespace fgmcal {
namespace {

using test_support::process_threads;

TEST(ThreadPool, RunsEveryPieceOnceAndReturnsOnlyWhenAllAreDone) {
  ThreadPool pool(3);
  for (int round = 0; round < 200; ++round) {
    const size_t n = 1 + static_cast<size_t>(round % 9);
    std::vector<std::atomic<int>> runs(n);
    pool.parallel_for(n, [&](size_t i) {
      if (round % 50 == 0 && i == n - 1) std::this_thread::sleep_for(std::chrono::milliseconds(5));
      ++runs[i];
    });
    for (size_t i = 0; i < n; ++i) ASSERT_EQ(runs[i].load(), 1) << "round " << round << " piece " << i;
  }
}

TEST(ThreadPool, PiecesRunOnThePoolsThreadsAndNoThreadIsStartedPerCall) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "one CPU";
  ThreadPool pool(2);
  const int before = process_threads();
  std::set<std::thread::id> ids;
  std::mutex mu;
  for (int round = 0; round < 300; ++round) {
    pool.parallel_for(6, [&](size_t) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      std::lock_guard<std::mutex> l(mu);
      ids.insert(std::this_thread::get_id());
    });
    ASSERT_EQ(process_threads(), before) << "round " << round;
  }
  EXPECT_GE(ids.size(), 2u) << "pieces ran on the pool's threads too";
  EXPECT_LE(ids.size(), 3u) << "only the pool's two threads and the caller";
}

TEST(ThreadPool, ManyCallersAtOnceEachGetAllTheirPieces) {
  ThreadPool pool(1);
  std::vector<std::thread> callers;
  std::atomic<int> bad{0};
  for (int c = 0; c < 8; ++c) {
    callers.emplace_back([&, c] {
      for (int round = 0; round < 100; ++round) {
        std::vector<int> out(5, 0);
        pool.parallel_for(out.size(), [&](size_t i) { out[i] = c * 1000 + round + static_cast<int>(i); });
        for (size_t i = 0; i < out.size(); ++i)
          if (out[i] != c * 1000 + round + static_cast<int>(i)) ++bad;
      }
    });
  }
  for (auto& t : callers) t.join();
  EXPECT_EQ(bad.load(), 0);
}

TEST(ThreadPool, APoolOfNoThreadsRunsEverythingOnTheCaller) {
  ThreadPool pool(0);
  EXPECT_EQ(pool.width(), 1u);
  std::vector<std::thread::id> ids(4);
  pool.parallel_for(4, [&](size_t i) { ids[i] = std::this_thread::get_id(); });
  for (auto id : ids) EXPECT_EQ(id, std::this_thread::get_id());
  bool a = false, b = false;
  pool.run([&] { a = true; }, [&] { b = true; });
  EXPECT_TRUE(a && b);
}

TEST(ThreadPool, TheSharedPoolIsOneAndStartsItsThreadsOnce) {
  ThreadPool& p = ThreadPool::shared();
  EXPECT_EQ(&p, &ThreadPool::shared());
  EXPECT_LE(p.width(), 4u);
  p.parallel_for(4, [](size_t) {});
  const int before = process_threads();
  for (int i = 0; i < 100; ++i) p.parallel_for(4, [](size_t) {});
  EXPECT_EQ(process_threads(), before);
}

TEST(ThreadPool, TheWidthIsTheEnvironmentsWhenValidElseTheAllowedCpusUpToFour) {
  EXPECT_EQ(ThreadPool::width_for(nullptr, 2), 2u);
  EXPECT_EQ(ThreadPool::width_for(nullptr, 1), 1u);
  EXPECT_EQ(ThreadPool::width_for(nullptr, 0), 1u);
  EXPECT_EQ(ThreadPool::width_for(nullptr, 64), 4u);
  EXPECT_EQ(ThreadPool::width_for("1", 8), 1u);
  EXPECT_EQ(ThreadPool::width_for("6", 2), 6u);
  for (const char* bad : {"", "0", "-3", "65", "2x", "x"}) EXPECT_EQ(ThreadPool::width_for(bad, 3), 3u) << bad;
  const unsigned cpus = ThreadPool::available_cpus();
  EXPECT_GE(cpus, 1u);
  EXPECT_LE(cpus, std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace
}  // namespace fgmcal
