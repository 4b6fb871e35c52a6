#include "fgmcal/cal_file.h"

#include <gtest/gtest.h>

#include <cmath>

#include "fgmcal/iso_time.h"

namespace fgmcal {
namespace {

constexpr const char* kRec1 =
    "2007-02-28T09:38:55.123Z 3.61 11.00 5.35 0.08291 -0.003200 -0.99635 -0.00041 -1.00000 0.00116 "
    "-0.99654 -0.00292 -0.08448 3.0";
constexpr const char* kRec2 = "2007-03-01T00:00:00.000Z 1 2 3 1 0 0 0 1 0 0 0 1 2.9";

std::string err_of(const std::string& text) {
  auto r = CalFile::parse(text, "thx_fgmcal.txt");
  EXPECT_FALSE(r.is_ok()) << text;
  return r.is_ok() ? std::string() : r.status().message();
}

TEST(CalFileParse, ReadsFourteenTokenRecords) {
  auto r = CalFile::parse(std::string(kRec1) + "\n" + kRec2 + "\n", "f");
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const CalFile& f = r.value();
  ASSERT_EQ(f.size(), 2u);
  EXPECT_DOUBLE_EQ(f[0].time, 1172655535.123);
  EXPECT_EQ(f[0].offset, Eigen::Vector3d(3.61, 11.00, 5.35));
  EXPECT_EQ(f[0].matrix(0, 2), -0.99635);  // row-major: token m02
  EXPECT_EQ(f[0].matrix(2, 0), -0.99654);  // token m20
  EXPECT_EQ(f[0].matrix(1, 1), -1.0);
  EXPECT_EQ(f[0].spin_period, 3.0);
  EXPECT_FALSE(f[0].has_bz_drift);
  EXPECT_EQ(f[1].spin_period, 2.9);
}

TEST(CalFileParse, ToleratesCrlfBlankLinesCommentsAndEnDashes) {
  const std::string text = "# header comment\r\n\r\n   \r\n" + std::string(kRec2) +
                           "\r\n# another\r\n2007-03-02T00:00:00Z \xE2\x80\x93"
                           "1.5 2 3 1 0 0 0 1 0 0 0 1 3\r\n";
  auto r = CalFile::parse(text, "f");
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  ASSERT_EQ(r.value().size(), 2u);
  EXPECT_EQ(r.value()[1].offset[0], -1.5);
  EXPECT_EQ(r.value()[1].spin_period, 3.0);  // no '\r' left in the last token
}

TEST(CalFileParse, ReadsTheUnicodeMinusSignAsMinus) {
  // U+2212 MINUS SIGN (E2 88 92) in an offset and a matrix element, as the
  // README's conventions table promises.
  const std::string text =
      "2007-03-02T00:00:00Z \xE2\x88\x92"
      "2.25 2 3 1 0 0 0 \xE2\x88\x92"
      "1 0 0 0 1 3\n";
  auto r = CalFile::parse(text, "f");
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_EQ(r.value()[0].offset[0], -2.25);
  EXPECT_EQ(r.value()[0].matrix(1, 1), -1.0);
  // Any other non-ASCII sign is an error naming the place, not a silent 0.
  EXPECT_NE(err_of("2007-03-02T00:00:00Z \xE2\x88\x93"
                   "2.25 2 3 1 0 0 0 1 0 0 0 1 3\n")
                .find(":1:"),
            std::string::npos);
}

TEST(CalFileParse, ReadsSixteenTokenProbeERecords) {
  auto r = CalFile::parse("2024-01-01T00:00:00Z 1 2 3 1 0 0 0 1 0 0 0 1 3 0.5 -0.25\n", "the_fgmcal.txt");
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  EXPECT_TRUE(r.value()[0].has_bz_drift);
  EXPECT_EQ(r.value()[0].bz_intercept, 0.5);
  EXPECT_EQ(r.value()[0].bz_slope, -0.25);
}

TEST(CalFileParse, ErrorsNameFileLineAndToken) {
  EXPECT_EQ(err_of("# c\n2007-01-01T00:00:00Z 1 2 3\n"),
            "thx_fgmcal.txt:2: expected 14 or 16 tokens, found 4 (too few)");
  EXPECT_EQ(err_of("2007-01-01T00:00:00Z 1 2 3 1 0 0 0 1 0 0 0 1 3 0\n"),
            "thx_fgmcal.txt:1: expected 14 or 16 tokens, found 15 (too many)");
  EXPECT_EQ(err_of("2007-01-01T00:00:00Z 1 2 3 1 0 0 0 x1 0 0 0 1 3\n"),
            "thx_fgmcal.txt:1: m11 is not a number (token 9 'x1')");
  EXPECT_EQ(err_of("2007-01-01T00:00:00Z 1 nan 3 1 0 0 0 1 0 0 0 1 3\n"),
            "thx_fgmcal.txt:1: Oy is not finite (token 3 'nan')");
  EXPECT_EQ(err_of("2007-01-01T00:00:00Z 1 2 3 1 0 0 0 1 0 0 0 inf 3\n"),
            "thx_fgmcal.txt:1: m22 is not finite (token 13 'inf')");
  EXPECT_EQ(err_of("2007-02-30T00:00:00Z 1 2 3 1 0 0 0 1 0 0 0 1 3\n"),
            "thx_fgmcal.txt:1: unparsable time (token 1 '2007-02-30T00:00:00Z')");
  EXPECT_EQ(err_of(std::string(kRec2) + "\n" + kRec2 + "\n"),
            "thx_fgmcal.txt:2: time not strictly increasing (token 1 '2007-03-01T00:00:00.000Z' is not after "
            "the previous record 2007-03-01T00:00:00.000Z)");
  EXPECT_EQ(err_of("2007-01-01T00:00:00Z 1 2 3 1 2 3 2 4 6 0 0 1 3\n"),
            "thx_fgmcal.txt:1: singular calibration matrix (det 0, tokens 5-13)");
  EXPECT_EQ(err_of("2007-01-01T00:00:00Z 1 2 3 1 0 0 0 1 0 0 0 1 0\n"),
            "thx_fgmcal.txt:1: spin period must be 0.5..60 s (token 14 '0')");
  EXPECT_EQ(err_of("2007-01-01T00:00:00Z 1 2 3 1 0 0 0 1 0 0 0 1 3.0.1\n"),
            "thx_fgmcal.txt:1: spin_period is not a number (token 14 '3.0.1')");
  EXPECT_EQ(err_of("\n# only comments\n\r\n"), "thx_fgmcal.txt: no calibration records");
  EXPECT_EQ(err_of(""), "thx_fgmcal.txt: no calibration records");
}

TEST(CalFileParse, DecreasingTimeIsRejected) {
  const std::string msg = err_of(std::string(kRec2) + "\n" + kRec1 + "\n");
  EXPECT_NE(msg.find("thx_fgmcal.txt:2: time not strictly increasing"), std::string::npos) << msg;
}

TEST(CalFileParse, MissingFileIsAnIoError) {
  auto r = CalFile::load("/nonexistent/tha_fgmcal.txt");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), Status::Code::kIoError);
  // The reason from the system, not only the fact (issue 12: errors name the place and the reason).
  EXPECT_EQ(r.status().message(), "/nonexistent/tha_fgmcal.txt: cannot open cal file: No such file or directory");
}

CalFile three_records() {
  auto r = CalFile::parse(
      "2007-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3\n"
      "2007-01-02T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3\n"
      "2007-01-03T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3\n",
      "f");
  return r.value();
}

TEST(CalFileSelect, StepFunctionEdges) {
  const CalFile f = three_records();
  const double t0 = f[0].time, t1 = f[1].time, t2 = f[2].time;
  EXPECT_EQ(f.select(t0 - 1e6), 0u);  // before the first: the first
  EXPECT_EQ(f.select(t0), 0u);        // exactly at a record: that record
  EXPECT_EQ(f.select(std::nextafter(t1, 0)), 0u);
  EXPECT_EQ(f.select(t1), 1u);
  EXPECT_EQ(f.select(t2 - 0.001), 1u);
  EXPECT_EQ(f.select(t2), 2u);
  EXPECT_EQ(f.select(t2 + 1e9), 2u);  // after the last: the last
  EXPECT_EQ(f.next_change(0), t1);
  EXPECT_TRUE(std::isinf(f.next_change(2)));
}

TEST(CalFileSelect, BzDriftExtrapolatesBackwardsButNotForwards) {
  auto r = CalFile::parse(
      "2024-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3 1.0 0.5\n"
      "2024-01-02T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3 2.0 0.25\n",
      "f");
  ASSERT_TRUE(r.is_ok());
  const CalFile& f = r.value();
  const double t0 = f[0].time, t1 = f[1].time;
  EXPECT_DOUBLE_EQ(f.bz_correction(0, t0), 1.0);
  EXPECT_DOUBLE_EQ(f.bz_correction(0, t0 + 7200), 1.0 + 0.5 * 2);  // slope per hour
  EXPECT_DOUBLE_EQ(f.bz_correction(1, t1), 2.0);
  EXPECT_DOUBLE_EQ(f.bz_correction(1, t1 + 7200), 2.0);  // after the last record: its intercept only
  // Before the first record the mission applies the first record's formula:
  // 1.0 + 0.5 * (-2 h) = 0.0 (MISSION_PROCESSING.md 1.1).
  EXPECT_DOUBLE_EQ(f.bz_correction(0, t0 - 7200), 0.0);
}

TEST(CalFileParse, BzTokensReadForProbeEOnlyUnderTheMissionRule) {
  const std::string text = "2024-01-01T00:00:00Z 0 0 0 1 0 0 0 1 0 0 0 1 3 1.0 0.5\n";
  CalParseOptions mission;
  mission.bz_drift_probe_e_only = true;
  auto e = CalFile::parse(text, "/x/the_fgmcal.txt", mission);
  ASSERT_TRUE(e.is_ok()) << e.status().message();
  EXPECT_EQ(e.value().probe(), kProbeE);
  EXPECT_TRUE(e.value()[0].has_bz_drift);
  auto a = CalFile::parse(text, "/x/tha_fgmcal.txt", mission);
  ASSERT_TRUE(a.is_ok());
  EXPECT_EQ(a.value().probe(), 0);
  EXPECT_FALSE(a.value()[0].has_bz_drift);  // a 14-token record
  EXPECT_EQ(a.value().bz_correction(0, a.value()[0].time + 3600), 0.0);
  auto unknown = CalFile::parse(text, "/x/cal.txt", mission);
  ASSERT_FALSE(unknown.is_ok());
  EXPECT_NE(unknown.status().message().find("/x/cal.txt:1: 16-token record"), std::string::npos)
      << unknown.status().message();
  EXPECT_NE(unknown.status().message().find("unknown probe"), std::string::npos);
  mission.probe = kProbeE;  // --probe the
  auto given = CalFile::parse(text, "/x/cal.txt", mission);
  ASSERT_TRUE(given.is_ok());
  EXPECT_TRUE(given.value()[0].has_bz_drift);
  // The document's rule (seed profile): read for any probe, as before.
  auto seed = CalFile::parse(text, "/x/tha_fgmcal.txt");
  ASSERT_TRUE(seed.is_ok());
  EXPECT_TRUE(seed.value()[0].has_bz_drift);
}

TEST(CalFileParse, ProbeFromFileName) {
  EXPECT_EQ(probe_from_cal_file_name("thb_fgmcal.txt"), 1);
  EXPECT_EQ(probe_from_cal_file_name("/a/b/the_fgmcal.txt"), 4);
  EXPECT_EQ(probe_from_cal_file_name("/a/tha_fgmcal.txt.part"), 0);
  EXPECT_EQ(probe_from_cal_file_name("thf_fgmcal.txt"), -1);
  EXPECT_EQ(probe_from_cal_file_name("/thb/cal.txt"), -1);
  EXPECT_EQ(probe_from_cal_file_name("tha.txt"), -1);
}

TEST(CalFileWrite, RoundTripsExactly) {
  CalRecord a;
  a.time = *parse_iso_time("2008-05-06T07:08:09.010Z");
  a.offset = Eigen::Vector3d(0.1, -1.0 / 3.0, 12345.678901234);
  a.matrix << 0.08291, -0.0032, -0.99635, -0.00041, -1.0, 0.00116, -0.99654, -0.00292, 1e-17 - 0.08448;
  a.spin_period = 3.0333333333333;
  CalRecord b = a;
  b.time += 86400;
  b.has_bz_drift = true;
  b.bz_intercept = 0.7;
  b.bz_slope = -1e-3;
  const CalFile f = CalFile::from_records({a, b}, "x");
  auto back = CalFile::parse(f.to_text(), "back");
  ASSERT_TRUE(back.is_ok()) << back.status().message();
  ASSERT_EQ(back.value().size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back.value()[i].offset, f[i].offset);
    EXPECT_EQ(back.value()[i].matrix, f[i].matrix);
    EXPECT_EQ(back.value()[i].spin_period, f[i].spin_period);
    EXPECT_NEAR(back.value()[i].time, f[i].time, 5e-4);
  }
  EXPECT_TRUE(back.value()[1].has_bz_drift);
  EXPECT_EQ(back.value()[1].bz_slope, -1e-3);
}

TEST(FormatDouble, ShortestRoundTrip) {
  EXPECT_EQ(format_double(0.1), "0.1");
  EXPECT_EQ(format_double(-2.0), "-2");
  EXPECT_EQ(format_double(std::nan("")), "nan");
  const double v = 1.0 / 7.0;
  EXPECT_EQ(std::stod(format_double(v)), v);
}

}  // namespace
}  // namespace fgmcal
