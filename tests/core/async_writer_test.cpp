#include "fgmcal/async_writer.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace fgmcal {
namespace {

AsyncWriter::Sink file_sink(std::FILE* f) {
  return [f](const char* p, size_t n) -> std::string {
    return std::fwrite(p, 1, n, f) == n ? std::string() : std::string(std::strerror(errno));
  };
}

TEST(AsyncWriter, WritesEveryPieceInOrder) {
  const std::string path = ::testing::TempDir() + "/async_writer.txt";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  std::vector<std::string> bufs(2);
  std::string want;
  {
    AsyncWriter w(file_sink(f));
    for (int k = 0; k < 1000; ++k) {
      std::string& b = bufs[static_cast<size_t>(k % 2)];  // the caller's alternating buffers
      b = "batch " + std::to_string(k) + " first half;second half " + std::to_string(k) + "\n";
      const size_t cut = b.find(';');
      ASSERT_TRUE(w.write(b.data(), cut, b.data() + cut + 1, b.size() - cut - 1).is_ok());
      want += b.substr(0, cut) + b.substr(cut + 1);
    }
    ASSERT_TRUE(w.finish().is_ok());
  }
  std::fclose(f);
  std::FILE* r = std::fopen(path.c_str(), "rb");
  std::string got(want.size() + 10, '\0');
  got.resize(std::fread(got.data(), 1, got.size(), r));
  std::fclose(r);
  EXPECT_EQ(got, want);
  std::remove(path.c_str());
}

TEST(AsyncWriter, AFailedWriteIsReportedWithItsReason) {
  std::FILE* f = std::fopen("/dev/full", "wb");
  ASSERT_NE(f, nullptr);
  std::setvbuf(f, nullptr, _IONBF, 0);  // each write reaches the device
  const std::string b(1 << 16, 'x');
  AsyncWriter w(file_sink(f));
  ASSERT_TRUE(w.write(b.data(), b.size(), b.data(), 0).is_ok());  // the previous write (none) succeeded
  const Status st = w.finish();
  ASSERT_FALSE(st.is_ok());
  EXPECT_EQ(st.message(), "output: write failed: No space left on device");
  EXPECT_FALSE(w.write(b.data(), 1, b.data(), 0).is_ok());  // and stays failed
  std::fclose(f);
}

// A sink held shut until open() is called: what it has written so far and
// how many writes it has begun.
class GatedSink {
 public:
  AsyncWriter::Sink sink() {
    return [this](const char* p, size_t n) -> std::string {
      std::unique_lock<std::mutex> lock(mu_);
      ++begun_;
      cv_.notify_all();
      cv_.wait(lock, [this] { return open_; });
      text_.append(p, n);
      return std::string();
    };
  }
  void open() {
    std::lock_guard<std::mutex> lock(mu_);
    open_ = true;
    cv_.notify_all();
  }
  bool wait_begun(int n) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::seconds(10), [&] { return begun_ >= n; });
  }
  std::string text() {
    std::lock_guard<std::mutex> lock(mu_);
    return text_;
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool open_ = false;
  int begun_ = 0;
  std::string text_;
};

TEST(AsyncWriter, QueuesUpToItsDepthThenWaits) {
  GatedSink gate;
  const std::string pieces[5] = {"a", "b", "c", "d", "e"};
  AsyncWriter w(gate.sink(), 3);
  ASSERT_TRUE(w.write(pieces[0].data(), 1, nullptr, 0).is_ok());
  ASSERT_TRUE(gate.wait_begun(1));  // "a" is being written, and held
  ASSERT_TRUE(w.write(pieces[1].data(), 1, nullptr, 0).is_ok());
  ASSERT_TRUE(w.write(pieces[2].data(), 1, nullptr, 0).is_ok());  // three queued: returns at once
  std::atomic<bool> fourth_returned{false};
  std::thread t([&] {
    EXPECT_TRUE(w.write(pieces[3].data(), 1, nullptr, 0).is_ok());
    fourth_returned = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(fourth_returned.load());  // a fourth waits for a slot
  gate.open();
  t.join();
  EXPECT_TRUE(fourth_returned.load());
  ASSERT_TRUE(w.write(pieces[4].data(), 1, nullptr, 0).is_ok());
  ASSERT_TRUE(w.finish().is_ok());
  EXPECT_EQ(gate.text(), "abcde");  // in the order handed over
}

TEST(AsyncWriter, OfDepthOneWaitsForThePreviousWrite) {
  GatedSink gate;
  const std::string a = "a", b = "b";
  AsyncWriter w(gate.sink());
  ASSERT_TRUE(w.write(a.data(), 1, nullptr, 0).is_ok());
  ASSERT_TRUE(gate.wait_begun(1));
  std::atomic<bool> second_returned{false};
  std::thread t([&] {
    EXPECT_TRUE(w.write(b.data(), 1, nullptr, 0).is_ok());
    second_returned = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_FALSE(second_returned.load());
  gate.open();
  t.join();
  ASSERT_TRUE(w.finish().is_ok());
  EXPECT_EQ(gate.text(), "ab");
}

}  // namespace
}  // namespace fgmcal
