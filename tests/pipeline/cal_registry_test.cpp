#include "cal_registry.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

namespace fgmcal {
namespace {

namespace fs = std::filesystem;

class CalWatcherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("fgmcal_watch_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const std::string& probe, const std::string& text) {
    const fs::path tmp = dir_ / (probe + ".tmp");
    std::ofstream(tmp) << text;
    fs::rename(tmp, dir_ / (probe + "_fgmcal.txt"));
  }
  static std::string rec(double ox) {
    return "2020-01-01T00:00:00Z " + std::to_string(ox) + " 0 0 1 0 0 0 1 0 0 0 1 3\n";
  }
  CalWatcher make() {
    // stable_ms 0: a change is taken on the second poll that sees it (deterministic steps).
    return CalWatcher(
        dir_.string(), 10, reg_, counters_,
        [this](bool err, const std::string& m) { (err ? errors_ : infos_).push_back(m); }, 0);
  }
  fs::path dir_;
  CalRegistry reg_;
  DaemonCounters counters_;
  std::vector<std::string> errors_, infos_;
};

TEST_F(CalWatcherTest, LoadsAtStartAndReloadsOnceStable) {
  write("tha", rec(1));
  CalWatcher w = make();
  EXPECT_EQ(w.initial_load(), 1u);
  ASSERT_TRUE(reg_.get(0));
  EXPECT_EQ(reg_.get(0)->version, 1u);
  EXPECT_FALSE(reg_.get(1));
  const uint64_t gen = reg_.generation();
  write("tha", rec(2) + rec(0).replace(0, 4, "2021"));
  w.poll_once();  // change seen, not yet stable
  EXPECT_EQ(reg_.get(0)->version, 1u);
  w.poll_once();  // unchanged since the previous poll: taken
  ASSERT_EQ(reg_.get(0)->version, 2u);
  EXPECT_EQ(reg_.get(0)->file.size(), 2u);
  EXPECT_EQ(reg_.get(0)->file[0].offset[0], 2.0);
  EXPECT_GT(reg_.generation(), gen);
  EXPECT_EQ(counters_.reloads_ok.load(), 1u);
  w.poll_once();  // no change: nothing happens
  EXPECT_EQ(reg_.get(0)->version, 2u);
}

TEST_F(CalWatcherTest, BadEmptyIncompleteAndDeletedFilesKeepTheOldVersion) {
  write("thb", rec(5));
  CalWatcher w = make();
  w.initial_load();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"2020-01-01T00:00:00Z 1 2 3\n", "expected 14 or 16 tokens"},
      {"", "empty file"},
      {"2020-01-01T00:00:00Z 1 0 0 1 0 0 0 1 0 0 0 1 3", "no final newline"},
  };
  uint64_t failed = 0;
  for (const auto& [text, why] : cases) {
    write("thb", text);
    w.poll_once();
    w.poll_once();
    EXPECT_EQ(counters_.reloads_failed.load(), ++failed) << why;
    ASSERT_FALSE(errors_.empty());
    EXPECT_NE(errors_.back().find(why), std::string::npos) << errors_.back();
    EXPECT_NE(errors_.back().find("keeping version 1 in service"), std::string::npos) << errors_.back();
    EXPECT_EQ(reg_.get(1)->version, 1u);
    EXPECT_EQ(reg_.get(1)->file[0].offset[0], 5.0);
    w.poll_once();  // one error per change, not per poll
    EXPECT_EQ(counters_.reloads_failed.load(), failed);
  }
  fs::remove(dir_ / "thb_fgmcal.txt");
  w.poll_once();
  w.poll_once();
  EXPECT_EQ(counters_.reloads_failed.load(), ++failed);
  EXPECT_NE(errors_.back().find("deleted"), std::string::npos);
  EXPECT_EQ(reg_.get(1)->version, 1u);
  write("thb", rec(6));
  w.poll_once();
  w.poll_once();
  EXPECT_EQ(reg_.get(1)->version, 2u);
  EXPECT_EQ(reg_.get(1)->file[0].offset[0], 6.0);
}

TEST_F(CalWatcherTest, ThreadPicksUpANewProbeWithinASecond) {
  CalWatcher w = make();
  EXPECT_EQ(w.initial_load(), 0u);
  w.start();
  write("the", rec(1));
  const auto t0 = std::chrono::steady_clock::now();
  while (!reg_.get(4) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const auto dt = std::chrono::steady_clock::now() - t0;
  w.stop();
  ASSERT_TRUE(reg_.get(4));
  EXPECT_LT(dt, std::chrono::seconds(1));
}

}  // namespace
}  // namespace fgmcal
