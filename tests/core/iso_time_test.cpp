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

}  // namespace
}  // namespace fgmcal
