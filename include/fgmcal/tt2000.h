// CDF_TIME_TT2000: nanoseconds since J2000 (2000-01-01T12:00:00 TT), from
// unix seconds (UTC) through the leap-second table (CDF.md s.1 and s.5
// "TIME_TT2000 leap seconds": TT2000 = 86400 s x days since 2000-01-01 +
// time of day - 12 h + (TAI - UTC) + 32.184 s). The table ends with the leap
// second at the end of 2016-12-31 (TAI - UTC = 37 s from 2017-01-01), as
// cdflib's and JCDF's do; none has been announced since.
// Thread-safety: pure functions.
#pragma once

#include <cstdint>
#include <limits>

namespace fgmcal::cdf {

inline constexpr int64_t kTt2000Fill = std::numeric_limits<int64_t>::min();
// The table's last entry as a CDF's GDR records it (LeapSecondLastUpdated).
inline constexpr int32_t kLeapSecondsLastUpdated = 20170101;

// TAI - UTC in seconds at unix second `t` (UTC). REQUIRES: t >= 63072000 (1972-01-01).
int tai_minus_utc(int64_t unix_seconds);

// The TT2000 value of unix time `t`, rounded to the nanosecond; kTt2000Fill
// when t is not finite or before 1972-01-01 (the table's start).
int64_t tt2000_from_unix(double t);

// The inverse: unix seconds of a TT2000 value (NaN for the fill value).
double unix_from_tt2000(int64_t tt);

}  // namespace fgmcal::cdf
