#include "fgmcal/spin_harmonic_source.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "../support/alloc_counter.h"
#include "fgmcal/iso_time.h"

namespace fgmcal {
namespace {

namespace fs = std::filesystem;

class SpinHarmonicSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("fgmcal_harm_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    // One table, for tha in January 2020; no default table.
    std::ofstream(dir_ / "tha_20200101_20200131_avgdist.txt") << "0 0.1 0.2 0.3\n360 0.5 0.6 0.7\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  static double at(const char* iso) { return *parse_iso_time(iso); }
  fs::path dir_;
};

TEST_F(SpinHarmonicSourceTest, AMonthWithoutATableIsAnErrorNamingItAndTheFilesLookedFor) {
  SpinHarmonicSource src(dir_.string());
  auto hit = src.table_for(0, at("2020-01-31T23:59:59Z"));
  ASSERT_TRUE(hit.is_ok()) << hit.status().message();
  EXPECT_EQ(hit.value()->source(), (dir_ / "tha_20200101_20200131_avgdist.txt").string());
  // The month's first second after the table's last: February has none.
  auto miss = src.table_for(0, at("2020-02-01T00:00:00Z"));
  ASSERT_FALSE(miss.is_ok());
  EXPECT_EQ(miss.status().code(), Status::Code::kNotFound);
  const std::string d = dir_.string();
  EXPECT_EQ(miss.status().message(),
            "spin harmonics: no table for tha in 2020-02 (looked for " + d + "/tha_20200201_20200229_avgdist.txt " + d +
                "/tha/l1/fgm/0000/spin_cal/tha_20200201_20200229_avgdist.txt " + d + "/tha_default_avgdist.txt " + d +
                "/tha/l1/fgm/0000/spin_cal/tha_default_avgdist.txt)");
  // Another probe in the table's month: no table either.
  EXPECT_FALSE(src.table_for(1, at("2020-01-15T00:00:00Z")).is_ok());
}

TEST_F(SpinHarmonicSourceTest, AMissIsRememberedAndCostsNoAllocation) {
  SpinHarmonicSource src(dir_.string());
  ASSERT_TRUE(src.preload().is_ok());
  const double jan = at("2020-01-10T00:00:00Z"), nov = at("2023-11-14T22:13:20Z"), dec = at("2023-12-01T00:00:00Z");
  // Each miss is found (and its message made) once.
  const Status first_nov = src.table_for(0, nov).status(), first_dec = src.table_for(0, dec).status();
  ASSERT_FALSE(first_nov.is_ok());
  ASSERT_FALSE(first_dec.is_ok());
  ASSERT_TRUE(src.table_for(0, jan).is_ok());
  const long before = test::allocation_count();
  size_t misses = 0, hits = 0, other_message = 0;
  // Samples of a frame (the previous month again), then months alternating (the lookup).
  for (int i = 0; i < 1000; ++i) {
    for (double t : {nov + i, nov + i + 0.5, dec + i, jan + i}) {
      auto r = src.table_for(0, t);
      if (r.is_ok()) {
        ++hits;
        continue;
      }
      ++misses;
      // The month's one stored message, shared (not a copy of it).
      const std::string* want = t >= dec ? &first_dec.message() : &first_nov.message();
      if (&r.status().message() != want) ++other_message;
    }
  }
  EXPECT_EQ(test::allocation_count() - before, 0);
  EXPECT_EQ(misses, 3000u);
  EXPECT_EQ(hits, 1000u);
  EXPECT_EQ(other_message, 0u);
}

}  // namespace
}  // namespace fgmcal
