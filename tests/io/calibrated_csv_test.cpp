// The calibrated-CSV row writer every producer shares, against rows written
// out by hand: each column set, NaN and negative zero, the header lines.
#include "fgmcal/calibrated_csv.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace fgmcal {
namespace {

std::string row_text(const CalibratedRow& r, CalibratedCsvColumns c) {
  char buf[kMaxCalibratedRowChars];
  return std::string(buf, write_calibrated_row(buf, r, c));
}

CalibratedRow sample() {
  CalibratedRow r;
  r.t = 1704067200.25;
  r.x = -1.5;
  r.y = 0.1;
  r.z = std::numeric_limits<double>::quiet_NaN();
  r.flags = 6;
  r.cal_time = 1704067200;
  r.probe = "thc";
  r.sequence = 18446744073709551615ull;
  r.tone_x = 0.25;
  r.tone_y = -0.0;
  return r;
}

TEST(CalibratedCsv, EachColumnSetWritesItsColumnsInTheDocumentedOrder) {
  const CalibratedRow r = sample();
  EXPECT_EQ(row_text(r, {}), "1704067200.25,-1.5,0.1,nan,6,1704067200\n");
  EXPECT_EQ(row_text(r, {.frame = false, .spin_tone = true}), "1704067200.25,-1.5,0.1,nan,6,1704067200,0.25,-0\n");
  EXPECT_EQ(row_text(r, {.frame = true, .spin_tone = false}),
            "1704067200.25,-1.5,0.1,nan,6,1704067200,thc,18446744073709551615\n");
  EXPECT_EQ(row_text(r, {.frame = true, .spin_tone = true}),
            "1704067200.25,-1.5,0.1,nan,6,1704067200,thc,18446744073709551615,0.25,-0\n");
}

TEST(CalibratedCsv, HeadersNameTheSameColumns) {
  EXPECT_EQ(calibrated_csv_header({}), "time,bx,by,bz,flags,cal_time\n");
  EXPECT_EQ(calibrated_csv_header({.frame = false, .spin_tone = true}),
            "time,bx,by,bz,flags,cal_time,spin_tone_x,spin_tone_y\n");
  EXPECT_EQ(calibrated_csv_header({.frame = true, .spin_tone = false}),
            "time,bx,by,bz,flags,cal_time,probe,sequence\n");
  EXPECT_EQ(calibrated_csv_header({.frame = true, .spin_tone = true}),
            "time,bx,by,bz,flags,cal_time,probe,sequence,spin_tone_x,spin_tone_y\n");
}

TEST(CalibratedCsv, TheLongestRowFitsTheBudget) {
  CalibratedRow r;
  r.t = r.x = r.y = r.z = r.cal_time = r.tone_x = r.tone_y = -2.2250738585072014e-308;  // 24 characters each
  r.flags = 4294967295u;
  r.probe = "0123456789abcdef";
  r.sequence = 18446744073709551615ull;
  const std::string s = row_text(r, {.frame = true, .spin_tone = true});
  EXPECT_LT(s.size(), kMaxCalibratedRowChars);
  EXPECT_EQ(std::count(s.begin(), s.end(), ','), 9);
  EXPECT_EQ(s.back(), '\n');
}

}  // namespace
}  // namespace fgmcal
