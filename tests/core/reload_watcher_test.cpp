// ReloadWatcher: the one reload mechanism of the daemon's cal files, attitude,
// spin-harmonic tables, spin model and of the ZAP handler's CURVE lists
// (each an entry of a ReloadWatcher: what is tested here holds for all).
#include "fgmcal/reload_watcher.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "fgmcal/registry.h"

namespace fgmcal {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

class ReloadWatcherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("fgmcal_reload_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    file_ = (dir_ / "list.txt").string();
  }
  void TearDown() override { fs::remove_all(dir_); }
  static void write_in_place(const std::string& path, const std::string& text) { std::ofstream(path) << text; }
  // Watches `path` into text_: the version in service is the file's text.
  bool add(ReloadWatcher& w, const std::string& path) {
    return w.add(
        path,
        [this, path]() -> Result<std::string> {
          std::ifstream in(path);
          if (!in) return Status::io_error(path + ": cannot open");
          std::string t((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
          text_.set(std::make_shared<const std::string>(t));
          return "loaded " + t;
        },
        [this](bool ok, bool initial, const std::string& m) {
          reports_.push_back((ok ? "ok " : "failed ") + std::string(initial ? "first " : "") + m);
        });
  }
  std::string in_service() const { return text_.get() ? *text_.get() : "<none>"; }
  fs::path dir_;
  std::string file_;
  Registry<const std::string> text_;
  std::vector<std::string> reports_;
};

TEST_F(ReloadWatcherTest, AChangeIsTakenOnlyOnceItHasStayedTheSameForTheWindow) {
  write_in_place(file_, "a\n");
  ReloadWatcher w(10, milliseconds(150));
  ASSERT_TRUE(add(w, file_));
  EXPECT_EQ(in_service(), "a\n");
  ASSERT_EQ(reports_, std::vector<std::string>{"ok first loaded a\n"});
  // A writer that changes the file every 40 ms for 400 ms: none of its passing states is taken.
  const auto t0 = Clock::now();
  for (int i = 0; Clock::now() - t0 < milliseconds(400); ++i) {
    write_in_place(file_, std::string(static_cast<size_t>(i % 3), 'x'));
    for (int k = 0; k < 4; ++k) {
      w.poll_once();
      std::this_thread::sleep_for(milliseconds(10));
    }
    ASSERT_EQ(in_service(), "a\n") << "a passing state was taken";
  }
  write_in_place(file_, "b\n");
  const auto last_write = Clock::now();
  while (in_service() != "b\n" && Clock::now() - last_write < milliseconds(2000)) {
    w.poll_once();
    std::this_thread::sleep_for(milliseconds(5));
  }
  EXPECT_EQ(in_service(), "b\n");
  EXPECT_GE(Clock::now() - last_write, milliseconds(150)) << "taken before the window";
  EXPECT_EQ(reports_.back(), "ok loaded b\n");
  EXPECT_EQ(reports_.size(), 2u) << "one load per stable change";
  for (int k = 0; k < 3; ++k) w.poll_once();  // no change: nothing happens
  EXPECT_EQ(reports_.size(), 2u);
}

TEST_F(ReloadWatcherTest, WindowZeroTakesAChangeOnTheSecondPollThatSeesIt) {
  write_in_place(file_, "a\n");
  ReloadWatcher w(10, milliseconds(0));
  add(w, file_);
  write_in_place(file_, "bb\n");
  w.poll_once();
  EXPECT_EQ(in_service(), "a\n") << "taken on the poll that first saw it";
  w.poll_once();
  EXPECT_EQ(in_service(), "bb\n");
}

TEST_F(ReloadWatcherTest, AFileReplacedByARenameIsTakenAtOnceAnotherThreadMayPoll) {
  write_in_place(file_, "a\n");
  ReloadWatcher w(10, std::chrono::seconds(60));  // no in-place change could be taken in this test
  add(w, file_);
  w.start();
  write_in_place(file_ + ".new", "b\n");
  fs::rename(file_ + ".new", file_);
  w.poll_once();  // this thread's poll (the ZAP handler's before a handshake), the watcher's running
  EXPECT_EQ(in_service(), "b\n");
  write_in_place(file_, "c\n");  // in place: waits for the window
  w.poll_once();
  w.poll_once();
  EXPECT_EQ(in_service(), "b\n");
  w.stop();
}

TEST_F(ReloadWatcherTest, AFailedReReadKeepsTheVersionInServiceAndIsReportedOnce) {
  write_in_place(file_, "a\n");
  ReloadWatcher w(10, milliseconds(0));
  add(w, file_);
  fs::remove(file_);
  for (int k = 0; k < 4; ++k) w.poll_once();
  EXPECT_EQ(in_service(), "a\n");
  ASSERT_EQ(reports_.size(), 2u);
  EXPECT_EQ(reports_.back(), "failed " + file_ + ": cannot open");
}

TEST_F(ReloadWatcherTest, AMissingFileAtStartIsAFailedFirstLoadThenTakenWhenItAppears) {
  ReloadWatcher w(10, milliseconds(20));
  EXPECT_FALSE(add(w, file_));
  EXPECT_EQ(reports_.at(0), "failed first " + file_ + ": cannot open");
  w.start();
  write_in_place(file_, "late\n");
  const auto t0 = Clock::now();
  while (in_service() != "late\n" && Clock::now() - t0 < std::chrono::seconds(5))
    std::this_thread::sleep_for(milliseconds(5));
  w.stop();
  EXPECT_EQ(in_service(), "late\n");
}

TEST_F(ReloadWatcherTest, ADirectoryIsChangedByAFileTwoLevelsBelow) {
  fs::create_directories(dir_ / "tha" / "spin_cal");
  write_in_place((dir_ / "tha" / "spin_cal" / "t.txt").string(), "1\n");
  std::atomic<int> loads{0};  // the watcher's thread loads, this one reads
  ReloadWatcher w(10, milliseconds(20));
  w.add(
      dir_.string(),
      [&loads]() -> Result<std::string> {
        ++loads;
        return std::string("tables");
      },
      [](bool, bool, const std::string&) {});
  EXPECT_EQ(loads, 1);
  w.start();
  write_in_place((dir_ / "tha" / "spin_cal" / "t.txt").string(), "22\n");
  const auto t0 = Clock::now();
  while (loads < 2 && Clock::now() - t0 < std::chrono::seconds(5)) std::this_thread::sleep_for(milliseconds(5));
  w.stop();
  EXPECT_EQ(loads, 2);
}

}  // namespace
}  // namespace fgmcal
