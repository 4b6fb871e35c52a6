// The REQUIRES clauses of the calibrator and of cal-file selection are
// checked (FGMCAL_DCHECK) in debug and sanitizer builds; release builds
// compile them out, so these cases run in the ASan+UBSan stage of CI.
#include <gtest/gtest.h>

#include <vector>

#include "fgmcal/cal_file.h"
#include "fgmcal/calibrator.h"

namespace fgmcal {
namespace {

#if defined(FGMCAL_DCHECKS)
constexpr bool kChecked = true;
#else
constexpr bool kChecked = false;
#endif

CalRecord record_at(double t) {
  CalRecord r;
  r.time = t;
  r.spin_period = 3.0;
  return r;
}

TEST(Contracts, ApplyWithAnEmptyCalFileIsCaught) {
  if (!kChecked) GTEST_SKIP() << "contracts are compiled out of this build";
  EXPECT_DEATH(
      {
        std::vector<int32_t> c(4, 1);
        std::vector<double> o(4);
        Calibrator cal;
        SampleParams p;
        p.rate_hz = 4.0;
        cal.apply(CalFile{}, 1, p, TimeAxis{0.0, 4.0, {}}, CountsView{c, c, c}, SslView{o, o, o});
      },
      "empty CalFile");
}

TEST(Contracts, ApplyIntoASmallerOutputIsCaught) {
  if (!kChecked) GTEST_SKIP() << "contracts are compiled out of this build";
  EXPECT_DEATH(
      {
        std::vector<int32_t> c(4, 1);
        std::vector<double> o(3);
        const CalFile f = CalFile::from_records({record_at(0.0)}, "tha_fgmcal.txt");
        SampleParams p;
        p.rate_hz = 4.0;
        Calibrator().apply(f, 1, p, TimeAxis{0.0, 4.0, {}}, CountsView{c, c, c}, SslView{o, o, o});
      },
      "output smaller");
}

TEST(Contracts, ApplyAtAZeroRateIsCaught) {
  if (!kChecked) GTEST_SKIP() << "contracts are compiled out of this build";
  EXPECT_DEATH(
      {
        std::vector<int32_t> c(4, 1);
        std::vector<double> o(4);
        const CalFile f = CalFile::from_records({record_at(0.0)}, "tha_fgmcal.txt");
        SampleParams p;  // rate_hz stays 0
        Calibrator::apply_reference(f, CalOptions{}, p, TimeAxis{0.0, 4.0, {}}, CountsView{c, c, c}, SslView{o, o, o});
      },
      "sample rate");
}

TEST(Contracts, SelectOnAnEmptyCalFileIsCaught) {
  if (!kChecked) GTEST_SKIP() << "contracts are compiled out of this build";
  EXPECT_DEATH({ static_cast<void>(CalFile{}.select(0.0)); }, "select\\(\\) on an empty");
}

TEST(Contracts, RecordsOutOfOrderAreCaught) {
  if (!kChecked) GTEST_SKIP() << "contracts are compiled out of this build";
  EXPECT_DEATH(
      {
        static_cast<void>(CalFile::from_records({record_at(10.0), record_at(10.0)}, "x"));
      },
      "not strictly increasing");
}

TEST(Contracts, TheContractsHoldOnTheNormalPath) {
  std::vector<int32_t> c(4, 100);
  std::vector<double> o(4);
  const CalFile f = CalFile::from_records({record_at(0.0), record_at(100.0)}, "tha_fgmcal.txt");
  EXPECT_EQ(f.select(150.0), 1u);
  SampleParams p;
  p.rate_hz = 4.0;
  const ApplyReport r = Calibrator().apply(f, 1, p, TimeAxis{0.0, 4.0, {}}, CountsView{c, c, c}, SslView{o, o, o});
  EXPECT_EQ(r.records_used, 1u);
}

}  // namespace
}  // namespace fgmcal
