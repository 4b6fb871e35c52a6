#include "fgmcal/helper_thread.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

namespace fgmcal {
namespace {

TEST(HelperThread, RunsBothHalvesAndReturnsOnlyWhenBothAreDone) {
  HelperThread h;
  for (int round = 0; round < 200; ++round) {
    std::vector<int> out(1000, 0);
    std::atomic<bool> b_done{false};
    h.run([&] { for (int i = 0; i < 500; ++i) out[i] = round + i; },
          [&] {
            if (round % 50 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));  // b the slower half
            for (int i = 500; i < 1000; ++i) out[i] = round + i;
            b_done = true;
          });
    ASSERT_TRUE(b_done.load()) << "run returned before b finished, round " << round;
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(out[i], round + i) << "round " << round << " index " << i;
  }
}

TEST(HelperThread, SecondHalfRunsOnAnotherThreadWhenTheMachineHasTwo) {
  if (std::thread::hardware_concurrency() < 2) GTEST_SKIP() << "one CPU: both halves run on the caller";
  HelperThread h;
  std::thread::id a_id, b_id;
  h.run([&] { a_id = std::this_thread::get_id(); }, [&] { b_id = std::this_thread::get_id(); });
  EXPECT_EQ(a_id, std::this_thread::get_id());
  EXPECT_NE(b_id, a_id);
}

}  // namespace
}  // namespace fgmcal
