// ArchiveReader on a real SQLite file written by ArchiveWriter: a snapshot
// holds while frames are stored beside it, and the times-only read gives a
// frame's times and count without its values.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "fgm.pb.h"
#include "fgmcal/archive.h"

namespace fgmcal {
namespace {

namespace pb = themis::fgm::v1;

pb::SslFrame frame(double start, uint32_t n) {
  pb::SslFrame f;
  f.set_probe("tha");
  f.set_datatype(pb::FGH);
  f.set_start_time(start);
  f.set_sample_rate(128.0);
  f.set_sequence(static_cast<uint64_t>(start));
  f.set_flags(2);
  f.set_cal_version(5);
  for (uint32_t i = 0; i < n; ++i) {
    f.add_bx(i);
    f.add_by(-1.0 * i);
    f.add_bz(0.5 * i);
  }
  return f;
}

class ArchiveReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "/archive_reader_" + std::to_string(::getpid()) + ".db";
    std::remove(path_.c_str());
    auto w = ArchiveWriter::open(path_);
    ASSERT_TRUE(w.is_ok());
    writer_.emplace(std::move(w.value()));
  }
  void TearDown() override {
    writer_.reset();
    for (const char* ext : {"", "-wal", "-shm"}) std::remove((path_ + ext).c_str());
  }
  void store(double start, uint32_t n) {
    bool stored = false;
    ASSERT_TRUE(writer_->begin().is_ok());
    ASSERT_TRUE(writer_->insert(frame(start, n), &stored).is_ok());
    ASSERT_TRUE(writer_->commit().is_ok());
    ASSERT_TRUE(stored);
  }
  ArchiveReader reader() {
    auto r = ArchiveReader::open(path_);
    EXPECT_TRUE(r.is_ok());
    return std::move(r.value());
  }
  // The first-sample times of every frame of the one dataset `r` sees.
  static std::vector<double> starts(ArchiveReader& r, ArchiveReader::Columns cols) {
    auto ds = r.datasets();
    EXPECT_TRUE(ds.is_ok());
    std::vector<double> out;
    if (!ds.is_ok() || ds.value().size() != 1) return out;
    EXPECT_TRUE(r.frames(
                     ds.value()[0], 0, 1e10,
                     [&](const StoredFrame& f) {
                       out.push_back(f.start_time);
                       return true;
                     },
                     cols)
                    .is_ok());
    return out;
  }
  std::string path_;
  std::optional<ArchiveWriter> writer_;
};

TEST_F(ArchiveReaderTest, ASnapshotDoesNotSeeFramesStoredAfterIt) {
  store(1800000000.0, 1024);
  ArchiveReader r = reader();
  ASSERT_TRUE(r.begin_snapshot().is_ok());
  EXPECT_EQ(starts(r, ArchiveReader::Columns::kTimes), std::vector<double>({1800000000.0}));
  store(1800000008.0, 1024);  // after the snapshot began, and before it, in time
  store(1799999992.0, 1024);
  EXPECT_EQ(starts(r, ArchiveReader::Columns::kValues), std::vector<double>({1800000000.0}));
  ArchiveReader fresh = reader();
  EXPECT_EQ(starts(fresh, ArchiveReader::Columns::kValues),
            std::vector<double>({1799999992.0, 1800000000.0, 1800000008.0}));
}

TEST_F(ArchiveReaderTest, TimesOnlyGivesTimesAndCountsWithoutValues) {
  store(1800000000.0, 100);
  ArchiveReader r = reader();
  const auto ds = r.datasets();
  ASSERT_TRUE(ds.is_ok());
  ASSERT_EQ(ds.value().size(), 1u);
  for (const auto cols : {ArchiveReader::Columns::kTimes, ArchiveReader::Columns::kValues}) {
    int seen = 0;
    ASSERT_TRUE(r.frames(
                     ds.value()[0], 0, 1e10,
                     [&](const StoredFrame& f) {
                       ++seen;
                       EXPECT_EQ(f.start_time, 1800000000.0);
                       EXPECT_EQ(f.sample_rate, 128.0);
                       EXPECT_EQ(f.samples, 100u);
                       if (cols == ArchiveReader::Columns::kTimes) {
                         EXPECT_EQ(f.bx, nullptr);
                       } else {
                         EXPECT_NE(f.bz, nullptr);
                         EXPECT_EQ(f.flags, 2u);
                         EXPECT_EQ(f.cal_version, 5u);
                       }
                       return true;
                     },
                     cols)
                    .is_ok());
    EXPECT_EQ(seen, 1);
  }
}

}  // namespace
}  // namespace fgmcal
