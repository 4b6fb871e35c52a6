#include "fgmcal/iso_time.h"

#include <cmath>
#include <cstdio>

namespace fgmcal {
namespace {

bool digits(std::string_view s, size_t pos, size_t n, int* out) {
  if (pos + n > s.size()) return false;
  int v = 0;
  for (size_t i = pos; i < pos + n; ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
    v = v * 10 + (s[i] - '0');
  }
  *out = v;
  return true;
}

}  // namespace

std::optional<double> parse_iso_time(std::string_view s) {
  int y, mo, d, h, mi, se;
  if (!digits(s, 0, 4, &y) || s.size() < 19 || s[4] != '-' || !digits(s, 5, 2, &mo) || s[7] != '-' ||
      !digits(s, 8, 2, &d) || (s[10] != 'T' && s[10] != '/' && s[10] != ' ') || !digits(s, 11, 2, &h) || s[13] != ':' ||
      !digits(s, 14, 2, &mi) || s[16] != ':' || !digits(s, 17, 2, &se)) {
    return std::nullopt;
  }
  if (mo < 1 || mo > 12) return std::nullopt;
  const int mdays = static_cast<int>(days_in_month(y, static_cast<unsigned>(mo)));
  if (d < 1 || d > mdays || h > 23 || mi > 59 || se > 59) return std::nullopt;
  size_t pos = 19;
  double frac = 0.0;
  if (pos < s.size() && s[pos] == '.') {
    ++pos;
    const size_t start = pos;
    double scale = 0.1;
    while (pos < s.size() && s[pos] >= '0' && s[pos] <= '9') {
      frac += (s[pos] - '0') * scale;
      scale *= 0.1;
      ++pos;
    }
    if (pos == start) return std::nullopt;
  }
  if (pos < s.size() && s[pos] == 'Z') ++pos;
  if (pos != s.size()) return std::nullopt;
  const long long secs =
      days_from_civil(y, static_cast<unsigned>(mo), static_cast<unsigned>(d)) * 86400LL + h * 3600LL + mi * 60LL + se;
  return static_cast<double>(secs) + frac;
}

std::string format_iso_time(double t) {
  if (!std::isfinite(t)) return "invalid-time";
  long long ms = std::llround(t * 1000.0);
  long long secs = ms >= 0 ? ms / 1000 : -((-ms + 999) / 1000);
  const int milli = static_cast<int>(ms - secs * 1000);
  long long days = secs >= 0 ? secs / 86400 : -((-secs + 86399) / 86400);
  const long long sod = secs - days * 86400;
  const CivilDate date = civil_from_days(days);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02u-%02uT%02lld:%02lld:%02lld.%03dZ", static_cast<int>(date.year), date.month,
                date.day, sod / 3600, (sod / 60) % 60, sod % 60, milli);
  return buf;
}

}  // namespace fgmcal
