#include "fgmcal/spin_harmonics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace fgmcal {
namespace {

// The pure half of the step: a table's text and the shadows' text, no files
// (io's SpinHarmonicSource finds and reads those: tests/io).
TEST(SpinHarmonicTable, ParsesTheMissionsRowsAndInterpolatesInDegree) {
  auto t = SpinHarmonicTable::parse("0 1 2 3 extra\n\n 90\t3 4 5\n180 5 x 7\n", "t.txt");
  ASSERT_TRUE(t.is_ok()) << t.status().message();
  EXPECT_EQ(t.value().size(), 3u);
  EXPECT_EQ(t.value().source(), "t.txt");
  const auto mid = t.value().at(45.0);
  EXPECT_DOUBLE_EQ(mid[0], 2.0);
  EXPECT_DOUBLE_EQ(mid[1], 3.0);
  EXPECT_DOUBLE_EQ(mid[2], 4.0);
  // Beyond the last row: extrapolated from the last two; an unreadable field is NaN.
  const auto beyond = t.value().at(270.0);
  EXPECT_DOUBLE_EQ(beyond[0], 7.0);
  EXPECT_TRUE(std::isnan(beyond[1]));
  EXPECT_DOUBLE_EQ(beyond[2], 9.0);
}

TEST(SpinHarmonicTable, RefusesADegreeThatDoesNotIncreaseNamingTheLine) {
  auto t = SpinHarmonicTable::parse("0 1 2 3\n90 1 2 3\n90 1 2 3\n", "t.txt");
  ASSERT_FALSE(t.is_ok());
  EXPECT_EQ(t.status().message(), "t.txt:3: DEGREE does not increase");
  EXPECT_FALSE(SpinHarmonicTable::parse("0 1 2 3\n", "one.txt").is_ok());
}

TEST(ShadowIntervals, ParsesSortsAndMergesTheSpans) {
  auto s = ShadowIntervals::parse("start,stop\n30,40\n10,20\n15,25\n", "sh.csv");
  ASSERT_TRUE(s.is_ok()) << s.status().message();
  EXPECT_FALSE(s.value().contains(9.5));
  EXPECT_TRUE(s.value().contains(10.0));
  EXPECT_TRUE(s.value().contains(24.5));  // 15,25 merged into 10,20
  EXPECT_FALSE(s.value().contains(25.0));
  EXPECT_TRUE(s.value().contains(30.0));
  EXPECT_FALSE(s.value().contains(40.0));
  auto bad = ShadowIntervals::parse("10,20\n20,15\n", "sh.csv");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().message(), "sh.csv:2: expected start,stop (unix s, stop > start)");
}

}  // namespace
}  // namespace fgmcal
