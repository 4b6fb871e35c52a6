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
  // Returns the number of probes loaded. Window 0: a change is taken on the
  // second poll that sees it (deterministic steps).
  size_t watch(ReloadWatcher& w) {
    return watch_cal_files(w, dir_.string(), reg_, counters_,
                           [this](bool err, const std::string& m) { (err ? errors_ : infos_).push_back(m); });
  }
  std::shared_ptr<const CalSnapshot> in_service(size_t probe) const { return cal_in_service(reg_, probe); }
  fs::path dir_;
  CalRegistry reg_;
  DaemonCounters counters_;
  std::vector<std::string> errors_, infos_;
};

TEST_F(CalWatcherTest, LoadsAtStartAndReloadsOnceStable) {
  write("tha", rec(1));
  ReloadWatcher w(10, std::chrono::milliseconds(0));
  EXPECT_EQ(watch(w), 1u);
  ASSERT_TRUE(in_service(0));
  EXPECT_EQ(in_service(0)->version, 1u);
  EXPECT_FALSE(in_service(1));
  const uint64_t gen = reg_.generation();
  std::ofstream(dir_ / "tha_fgmcal.txt") << rec(2) + rec(0).replace(0, 4, "2021");  // in place
  w.poll_once();                                                                    // change seen, not yet stable
  EXPECT_EQ(in_service(0)->version, 1u);
  w.poll_once();  // unchanged since the previous poll: taken
  ASSERT_EQ(in_service(0)->version, 2u);
  EXPECT_EQ(in_service(0)->file.size(), 2u);
  EXPECT_EQ(in_service(0)->file[0].offset[0], 2.0);
  EXPECT_GT(reg_.generation(), gen);
  EXPECT_EQ(counters_.reloads_ok.load(), 1u);
  w.poll_once();  // no change: nothing happens
  EXPECT_EQ(in_service(0)->version, 2u);
  write("tha", rec(3));  // replaced by a rename: complete, taken on the poll that sees it
  w.poll_once();
  EXPECT_EQ(in_service(0)->version, 3u);
}

TEST_F(CalWatcherTest, BadEmptyIncompleteAndDeletedFilesKeepTheOldVersion) {
  write("thb", rec(5));
  ReloadWatcher w(10, std::chrono::milliseconds(0));
  watch(w);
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
    EXPECT_EQ(in_service(1)->version, 1u);
    EXPECT_EQ(in_service(1)->file[0].offset[0], 5.0);
    w.poll_once();  // one error per change, not per poll
    EXPECT_EQ(counters_.reloads_failed.load(), failed);
  }
  fs::remove(dir_ / "thb_fgmcal.txt");
  w.poll_once();
  w.poll_once();
  EXPECT_EQ(counters_.reloads_failed.load(), ++failed);
  EXPECT_NE(errors_.back().find("deleted"), std::string::npos);
  EXPECT_EQ(in_service(1)->version, 1u);
  write("thb", rec(6));
  w.poll_once();
  w.poll_once();
  EXPECT_EQ(in_service(1)->version, 2u);
  EXPECT_EQ(in_service(1)->file[0].offset[0], 6.0);
}

TEST_F(CalWatcherTest, ABadFileAtStartUpIsLoggedNotCountedAsAReload) {
  write("thc", "2020-01-01T00:00:00Z 1 2 3\n");
  ReloadWatcher w(10, std::chrono::milliseconds(0));
  EXPECT_EQ(watch(w), 0u);
  ASSERT_EQ(errors_.size(), 1u);
  EXPECT_NE(errors_[0].find("thc_fgmcal.txt"), std::string::npos) << errors_[0];
  // reloads_failed: re-reads after start-up that failed (docs/CONFIG.md "Reload").
  EXPECT_EQ(counters_.reloads_failed.load(), 0u);
  EXPECT_EQ(counters_.reloads_failed_per_probe[2].load(), 0u);
  write("thc", rec(1));
  w.poll_once();
  EXPECT_EQ(in_service(2)->version, 1u);
  EXPECT_EQ(counters_.reloads_ok.load(), 1u);
}

TEST_F(CalWatcherTest, ThreadPicksUpANewProbeWithinASecond) {
  ReloadWatcher w(10, std::chrono::milliseconds(0));
  EXPECT_EQ(watch(w), 0u);
  w.start();
  write("the", rec(1));
  const auto t0 = std::chrono::steady_clock::now();
  while (!in_service(4) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const auto dt = std::chrono::steady_clock::now() - t0;
  w.stop();
  ASSERT_TRUE(in_service(4));
  EXPECT_LT(dt, std::chrono::seconds(1));
}

}  // namespace
}  // namespace fgmcal
