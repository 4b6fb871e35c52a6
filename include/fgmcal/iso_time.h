// ISO-8601 UTC times <-> unix seconds (double), as used by th?_fgmcal.txt.
//
// Accepted: YYYY-MM-DDThh:mm:ss[.f...][Z]  (also a '/' or ' ' instead of 'T',
// as SPEDAS rewrites it). No leap seconds: unix time, like the mission's files.
// Thread-safety: pure functions.
#pragma once

#include <optional>
#include <string>
#include <string_view>

namespace fgmcal {

// Returns the unix time of `text`, or nullopt iff it is not a valid time of the
// accepted form (bad field, out-of-range month/day/hour/minute/second).
std::optional<double> parse_iso_time(std::string_view text);

// Formats `unix_seconds` as YYYY-MM-DDThh:mm:ss.mmmZ (milliseconds, rounded).
std::string format_iso_time(double unix_seconds);

// Days since 1970-01-01 of a proleptic Gregorian date.
long long days_from_civil(long long y, unsigned m, unsigned d);

}  // namespace fgmcal
