#include "fgmcal/iso_time.h"

#include <gtest/gtest.h>

namespace fgmcal {
namespace {

TEST(IsoTime, KnownInstants) {
  // Values from `date -u -d ... +%s`, independent of this code.
  EXPECT_DOUBLE_EQ(*parse_iso_time("1970-01-01T00:00:00Z"), 0.0);
  EXPECT_DOUBLE_EQ(*parse_iso_time("2007-02-28T09:38:55.123Z"), 1172655535.123);
  EXPECT_DOUBLE_EQ(*parse_iso_time("2000-02-29T23:59:59Z"), 951868799.0);
  EXPECT_DOUBLE_EQ(*parse_iso_time("2024-12-31T00:00:00.5"), 1735603200.5);
  EXPECT_DOUBLE_EQ(*parse_iso_time("2007-03-01/00:00:00.000Z"), 1172707200.0);
}

TEST(IsoTime, RejectsBadFields) {
  for (const char* bad :
       {"", "2007-02-29T00:00:00Z", "2007-13-01T00:00:00Z", "2007-01-01T24:00:00Z", "2007-01-01T00:60:00Z",
        "2007-01-01T00:00:60Z", "2007-01-01T00:00:00.Z", "2007-01-01T00:00:00ZZ", "2007-1-01T00:00:00Z",
        "abcd-01-01T00:00:00Z", "2007-01-01X00:00:00Z", "2007-01-00T00:00:00Z"}) {
    EXPECT_FALSE(parse_iso_time(bad).has_value()) << bad;
  }
}

TEST(IsoTime, FormatRoundTripsAtMilliseconds) {
  EXPECT_EQ(format_iso_time(1172655535.123), "2007-02-28T09:38:55.123Z");
  EXPECT_EQ(format_iso_time(0.0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(format_iso_time(951868799.9996), "2000-03-01T00:00:00.000Z");
  for (double t : {1.0, 86399.999, 1e9 + 0.25, 1.7e9 + 0.001}) {
    EXPECT_NEAR(*parse_iso_time(format_iso_time(t)), t, 5e-4) << t;
  }
}

// Days since 1970-01-01 from Python's datetime (date(y, m, d).toordinal() -
// date(1970, 1, 1).toordinal()); years 0 and below by its 400-year cycle
// (146097 days) from year 400 and year 1.
struct KnownDay {
  long long year;
  unsigned month, day;
  long long days;
};
constexpr KnownDay kKnownDays[] = {
    {1970, 1, 1, 0},       {1969, 12, 31, -1},      {1900, 1, 1, -25567}, {1900, 2, 28, -25509}, {1900, 3, 1, -25508},
    {1904, 2, 29, -24048}, {2000, 2, 29, 11016},    {2000, 3, 1, 11017},  {2000, 12, 31, 11322}, {2100, 2, 28, 47540},
    {2100, 3, 1, 47541},   {2024, 2, 29, 19782},    {2024, 3, 1, 19783},  {2023, 11, 14, 19675}, {1600, 2, 29, -135081},
    {1, 1, 1, -719162},    {9999, 12, 31, 2932896}, {0, 2, 29, -719469},  {0, 3, 1, -719468},    {-1, 3, 1, -719834},
    {-100, 3, 1, -755993}, {-399, 1, 1, -865259},
};

TEST(IsoTime, DaysFromCivilAndBackOnKnownDays) {
  for (const KnownDay& k : kKnownDays) {
    EXPECT_EQ(days_from_civil(k.year, k.month, k.day), k.days) << k.year << "-" << k.month << "-" << k.day;
    const CivilDate c = civil_from_days(k.days);
    EXPECT_EQ(c.year, k.year) << k.days;
    EXPECT_EQ(c.month, k.month) << k.days;
    EXPECT_EQ(c.day, k.day) << k.days;
  }
  static_assert(days_from_civil(2000, 3, 1) == 11017 && civil_from_days(-1).year == 1969, "usable in constexpr");
}

TEST(IsoTime, LeapYearsAndMonthLengths) {
  // As Python's calendar.isleap and calendar.monthrange.
  for (long long y : {2000LL, 2024LL, 1600LL, 4LL, 0LL, -4LL, -400LL}) EXPECT_TRUE(is_leap_year(y)) << y;
  for (long long y : {1900LL, 2100LL, 2023LL, 1700LL, 1LL, -1LL, -100LL}) EXPECT_FALSE(is_leap_year(y)) << y;
  EXPECT_EQ(days_in_month(2000, 2), 29u);
  EXPECT_EQ(days_in_month(2024, 2), 29u);
  EXPECT_EQ(days_in_month(1900, 2), 28u);
  EXPECT_EQ(days_in_month(2100, 2), 28u);
  EXPECT_EQ(days_in_month(2023, 2), 28u);
  const unsigned kCommon[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  for (unsigned m = 1; m <= 12; ++m) {
    EXPECT_EQ(days_in_month(2023, m), kCommon[m - 1]) << m;
    EXPECT_EQ(days_in_month(2024, m), kCommon[m - 1] + (m == 2 ? 1u : 0u)) << m;
  }
}

TEST(IsoTime, CivilFromDaysWalksEveryDayInOrder) {
  // Day by day from 1 Jan of year -801 to past 2400 (negative days, every
  // century rule): each day is the day after the one before, by the month
  // lengths, and days_from_civil gives its number back.
  long long days = days_from_civil(-801, 1, 1);
  CivilDate prev = civil_from_days(days);
  ASSERT_EQ(prev.year, -801);
  ASSERT_EQ(prev.month, 1u);
  ASSERT_EQ(prev.day, 1u);
  for (++days; days < days_from_civil(2401, 1, 1); ++days) {
    const CivilDate c = civil_from_days(days);
    CivilDate want = prev;
    if (++want.day > days_in_month(want.year, want.month)) {
      want.day = 1;
      if (++want.month > 12) {
        want.month = 1;
        ++want.year;
      }
    }
    ASSERT_TRUE(c.year == want.year && c.month == want.month && c.day == want.day)
        << days << ": " << c.year << "-" << c.month << "-" << c.day;
    ASSERT_EQ(days_from_civil(c.year, c.month, c.day), days);
    prev = c;
  }
  EXPECT_EQ(prev.year, 2400);
  EXPECT_EQ(prev.month, 12u);
  EXPECT_EQ(prev.day, 31u);
}

}  // namespace
}  // namespace fgmcal
