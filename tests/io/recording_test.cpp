#include "fgmcal/recording.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace fgmcal {
namespace {

namespace fs = std::filesystem;

fs::path temp(const std::string& name) {
  return fs::temp_directory_path() / ("fgmcal_rec_" + std::to_string(::getpid()) + "_" + name);
}

TEST(Recording, RoundTripsFramesInOrder) {
  const fs::path p = temp("rt.fgmrec");
  {
    auto w = RecordingWriter::create(p.string(), RecordingKind::kSsl);
    ASSERT_TRUE(w.is_ok()) << w.status().message();
    for (int i = 0; i < 100; ++i) {
      const std::string payload(static_cast<size_t>(i * 37), static_cast<char>(i));
      ASSERT_TRUE(w.value().append(1e9 + i, i % 2 ? "tha" : "dsl/thb", payload.data(), payload.size()).is_ok());
    }
  }
  EXPECT_TRUE(is_recording_file(p.string()));
  auto r = RecordingReader::open(p.string());
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r.value().kind(), RecordingKind::kSsl);
  RecordingFrame f;
  int n = 0;
  while (r.value().next(&f)) {
    EXPECT_EQ(f.recv_time, 1e9 + n);
    EXPECT_EQ(f.topic, n % 2 ? "tha" : "dsl/thb");
    EXPECT_EQ(f.payload, std::string(static_cast<size_t>(n * 37), static_cast<char>(n)));
    ++n;
  }
  EXPECT_EQ(n, 100);
  EXPECT_FALSE(r.value().torn_tail());
  r.value().rewind();
  EXPECT_TRUE(r.value().next(&f));
  EXPECT_EQ(f.recv_time, 1e9);
  // Append mode continues the same file.
  {
    auto w = RecordingWriter::create(p.string(), RecordingKind::kSsl, true);
    ASSERT_TRUE(w.is_ok());
    ASSERT_TRUE(w.value().append(5, "the", "x", 1).is_ok());
  }
  auto r2 = RecordingReader::open(p.string());
  int m = 0;
  while (r2.value().next(&f)) ++m;
  EXPECT_EQ(m, 101);
  EXPECT_FALSE(RecordingWriter::create(p.string(), RecordingKind::kRaw, true).is_ok());
  fs::remove(p);
}

TEST(Recording, EveryTornTailIsReadUpToTheLastCompleteFrame) {
  const fs::path p = temp("torn.fgmrec");
  {
    auto w = RecordingWriter::create(p.string(), RecordingKind::kRaw);
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(w.value().append(i, "tha", "payload-of-frame", 16).is_ok());
  }
  const auto full = fs::file_size(p);
  const uint64_t rec = 18 + 3 + 16;
  for (uint64_t cut = full - rec + 1; cut < full; ++cut) {  // every tear inside the last record
    fs::resize_file(p, cut);
    auto r = RecordingReader::open(p.string());
    ASSERT_TRUE(r.is_ok());
    RecordingFrame f;
    int n = 0;
    while (r.value().next(&f)) ++n;
    EXPECT_EQ(n, 2) << cut;
    EXPECT_TRUE(r.value().torn_tail()) << cut;
    EXPECT_NE(r.value().tail_message().find("torn tail at byte " + std::to_string(full - rec)), std::string::npos)
        << r.value().tail_message();
    // Restore the full file for the next cut.
    fs::remove(p);
    auto w = RecordingWriter::create(p.string(), RecordingKind::kRaw);
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(w.value().append(i, "tha", "payload-of-frame", 16).is_ok());
  }
  fs::remove(p);
}

TEST(Recording, CorruptionAndBadFilesAreReported) {
  const fs::path p = temp("bad.fgmrec");
  {
    auto w = RecordingWriter::create(p.string(), RecordingKind::kRaw);
    ASSERT_TRUE(w.value().append(1, "tha", "abcdef", 6).is_ok());
    ASSERT_TRUE(w.value().append(2, "tha", "ghijkl", 6).is_ok());
  }
  {
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(kRecordingHeaderSize + 18 + 3 + 6 + 18 + 3 + 2));
    f.put('X');  // flip a payload byte of the second record
  }
  auto r = RecordingReader::open(p.string());
  RecordingFrame f;
  EXPECT_TRUE(r.value().next(&f));
  EXPECT_FALSE(r.value().next(&f));
  EXPECT_NE(r.value().tail_message().find("checksum mismatch"), std::string::npos);
  std::ofstream(p, std::ios::trunc) << "not a recording at all, definitely not";
  EXPECT_EQ(RecordingReader::open(p.string()).status().message(), p.string() + ": not a recording (bad magic)");
  std::ofstream(p, std::ios::trunc) << "FGM";
  EXPECT_EQ(RecordingReader::open(p.string()).status().message(), p.string() + ": not a recording (short header)");
  fs::remove(p);
}

// Regression (found by fuzz_recording as a slowdown): a corrupt length field
// must end the read as a torn tail without allocating the claimed size.
TEST(Recording, ImplausibleLengthIsATornTailWithoutAllocating) {
  const fs::path p = temp("len.fgmrec");
  {
    auto w = RecordingWriter::create(p.string(), RecordingKind::kRaw);
    ASSERT_TRUE(w.value().append(1, "tha", "abc", 3).is_ok());
  }
  {
    std::ofstream f(p, std::ios::app | std::ios::binary);
    const unsigned char hdr[18] = {0x00, 0x00, 0x00, 0x0C};  // length 200 MB, then zeros
    f.write(reinterpret_cast<const char*>(hdr), sizeof hdr);
  }
  auto r = RecordingReader::open(p.string());
  RecordingFrame f;
  EXPECT_TRUE(r.value().next(&f));
  EXPECT_FALSE(r.value().next(&f));
  EXPECT_TRUE(r.value().torn_tail());
  EXPECT_NE(r.value().tail_message().find("incomplete record"), std::string::npos) << r.value().tail_message();
  EXPECT_LT(f.payload.capacity(), 1u << 20);
  fs::remove(p);
}

TEST(Recording, Crc32KnownValue) {
  EXPECT_EQ(crc32_ieee("123456789", 9), 0xCBF43926u);  // the standard check value
}

}  // namespace
}  // namespace fgmcal
