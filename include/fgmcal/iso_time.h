// ISO-8601 UTC times <-> unix seconds (double), as used by th?_fgmcal.txt,
// and the calendar arithmetic every layer uses (the HAPI times, the
// coordinate transforms' day of year, the spin-harmonic months).
//
// Accepted: YYYY-MM-DDThh:mm:ss[.f...][Z]  (also a '/' or ' ' instead of 'T',
// as SPEDAS rewrites it). No leap seconds: unix time, like the mission's files.
// Thread-safety: pure functions.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "fgmcal/check.h"

namespace fgmcal {

// The proleptic Gregorian calendar for any year (0 and negative years too),
// days counted from 1970-01-01 (negative before it). constexpr and in the
// header: the HAPI formatter and the per-sample coordinate transforms inline
// them, as they did their own copies.

// Returns true iff `year` is a leap year (2000 and 0 are; 1900 and 2100 are not).
constexpr bool is_leap_year(long long year) {
  return (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
}

namespace details {
inline constexpr unsigned kDaysInMonth[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
}  // namespace details

// The number of days of `month` in `year`. REQUIRES: 1 <= month <= 12.
constexpr unsigned days_in_month(long long year, unsigned month) {
  FGMCAL_DCHECK(month >= 1 && month <= 12, "days_in_month: a month 1..12");
  return month == 2 && is_leap_year(year) ? 29 : details::kDaysInMonth[month - 1];
}

// Days since 1970-01-01 of the date y-m-d (Howard Hinnant's days_from_civil:
// exact integer arithmetic by 400-year eras). REQUIRES: 1 <= m <= 12, 1 <= d <= 31.
constexpr long long days_from_civil(long long y, unsigned m, unsigned d) {
  FGMCAL_DCHECK(m >= 1 && m <= 12 && d >= 1 && d <= 31, "days_from_civil: a month 1..12, a day 1..31");
  y -= m <= 2;
  const long long era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<long long>(doe) - 719468;
}

struct CivilDate {
  long long year;
  unsigned month;  // 1..12
  unsigned day;    // 1..31
};

// The date of day `days` since 1970-01-01: the inverse of days_from_civil.
constexpr CivilDate civil_from_days(long long days) {
  const long long z = days + 719468;
  const long long era = (z >= 0 ? z : z - 146096) / 146097;
  const unsigned doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  const unsigned d = doy - (153 * mp + 2) / 5 + 1;
  const unsigned m = mp < 10 ? mp + 3 : mp - 9;
  return CivilDate{static_cast<long long>(yoe) + era * 400 + (m <= 2), m, d};
}

// Returns the unix time of `text`, or nullopt iff it is not a valid time of the
// accepted form (bad field, out-of-range month/day/hour/minute/second).
std::optional<double> parse_iso_time(std::string_view text);

// Formats `unix_seconds` as YYYY-MM-DDThh:mm:ss.mmmZ (milliseconds, rounded).
std::string format_iso_time(double unix_seconds);

}  // namespace fgmcal
