#include "fgmcal/async_writer.h"

#include <gtest/gtest.h>

#include <cerrno>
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

}  // namespace
}  // namespace fgmcal
