#include "fgmcal/tt2000.h"

#include <cmath>
#include <iterator>

namespace fgmcal::cdf {
namespace {

// (unix second at which it starts, TAI - UTC from then on): every leap second
// since 1972 (IERS Bulletin C; the same entries as cdflib's CDFLeapSeconds.txt
// from 1972 on).
struct Leap {
  int64_t from;
  int seconds;
};
constexpr Leap kLeaps[] = {
    {63072000, 10},   {78796800, 11},   {94694400, 12},   {126230400, 13},  {157766400, 14}, {189302400, 15},
    {220924800, 16},  {252460800, 17},  {283996800, 18},  {315532800, 19},  {362793600, 20}, {394329600, 21},
    {425865600, 22},  {489024000, 23},  {567993600, 24},  {631152000, 25},  {662688000, 26}, {709948800, 27},
    {741484800, 28},  {773020800, 29},  {820454400, 30},  {867715200, 31},  {915148800, 32}, {1136073600, 33},
    {1230768000, 34}, {1341100800, 35}, {1435708800, 36}, {1483228800, 37},
};

// Unix second of 2000-01-01T12:00:00 UTC; TT2000 0 is 64.184 s earlier in UTC.
constexpr int64_t kUnixNoon2000 = 946728000;
constexpr int64_t kTtMinusTaiNs = 32184000000;  // 32.184 s

}  // namespace

int tai_minus_utc(int64_t t) {
  int s = kLeaps[0].seconds;
  for (const Leap& l : kLeaps) {
    if (t < l.from) break;
    s = l.seconds;
  }
  return s;
}

int64_t tt2000_from_unix(double t) {
  if (!std::isfinite(t) || t < static_cast<double>(kLeaps[0].from) || t > 9.2e9) return kTt2000Fill;
  // Whole seconds and the fraction apart: the fraction of a double near 1.7e9
  // is exact, and their sum in ns would not be.
  const double whole = std::floor(t);
  const auto s = static_cast<int64_t>(whole);
  const auto frac_ns = static_cast<int64_t>(std::llround((t - whole) * 1e9));
  return (s - kUnixNoon2000 + tai_minus_utc(s)) * 1000000000 + kTtMinusTaiNs + frac_ns;
}

double unix_from_tt2000(int64_t tt) {
  if (tt == kTt2000Fill) return std::nan("");
  // TAI seconds since 2000-01-01T12:00 UTC-of-TAI, then the leap offset of the
  // UTC second it falls in (searched from the table's end).
  const int64_t tai_ns = tt - kTtMinusTaiNs;
  int64_t sec = tai_ns / 1000000000, ns = tai_ns % 1000000000;
  if (ns < 0) {
    ns += 1000000000;
    --sec;
  }
  const int64_t tai_unix = sec + kUnixNoon2000;  // unix second + TAI - UTC
  int leap = kLeaps[0].seconds;
  for (auto it = std::rbegin(kLeaps); it != std::rend(kLeaps); ++it) {
    if (tai_unix - it->seconds >= it->from) {
      leap = it->seconds;
      break;
    }
  }
  return static_cast<double>(tai_unix - leap) + static_cast<double>(ns) * 1e-9;
}

}  // namespace fgmcal::cdf
