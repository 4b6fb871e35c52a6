// The RFC 9110 pieces of the tree at /themis/ (details/tree_files.h): byte
// ranges, entity-tag lists, the path's percent-encoding and the index's HTML
// escaping; and the HTTP dates of both it and the HAPI server
// (details/http_date.h). Pure functions, no locale (strftime's and strptime's
// day and month names follow it; HTTP's are always English).
#include <cstdio>
#include <limits>

#include "details/tree_files.h"
#include "fgmcal/iso_time.h"

namespace fgmcal::details {
namespace {

constexpr const char* kDays[7] = {"Sun", "Mon", "Tue", "Wed", "Thu", "Fri", "Sat"};
constexpr const char* kMonths[12] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                     "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};

// The n digits of s at `at` as a number; false if any is not a digit (a
// leading space is taken as 0 when `space_ok`, for asctime's day).
bool digits(std::string_view s, size_t at, size_t n, int* v, bool space_ok = false) {
  if (at + n > s.size()) return false;
  *v = 0;
  for (size_t i = at; i < at + n; ++i) {
    if (space_ok && i == at && s[i] == ' ') continue;
    if (s[i] < '0' || s[i] > '9') return false;
    *v = *v * 10 + (s[i] - '0');
  }
  return true;
}

int month_at(std::string_view s, size_t at) {
  for (int m = 0; m < 12; ++m)
    if (s.substr(at, 3) == kMonths[m]) return m + 1;
  return 0;
}

// hh:mm:ss at `at` as seconds of the day, or -1.
int64_t time_of_day_at(std::string_view s, size_t at) {
  int h = 0, m = 0, sec = 0;
  if (!digits(s, at, 2, &h) || s.substr(at + 2, 1) != ":" || !digits(s, at + 3, 2, &m) || s.substr(at + 5, 1) != ":" ||
      !digits(s, at + 6, 2, &sec) || h > 23 || m > 59 || sec > 60)
    return -1;
  return h * 3600 + m * 60 + sec;
}

std::optional<int64_t> unix_of(int year, int month, int day, int64_t tod) {
  if (month < 1 || day < 1 || tod < 0 || static_cast<unsigned>(day) > days_in_month(year, static_cast<unsigned>(month)))
    return std::nullopt;
  return days_from_civil(year, static_cast<unsigned>(month), static_cast<unsigned>(day)) * 86400 + tod;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// 1*DIGIT, saturating (a position past any file is as good as the largest).
bool number(std::string_view s, uint64_t* v) {
  if (s.empty()) return false;
  *v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    const uint64_t d = static_cast<uint64_t>(c - '0');
    *v = *v > (std::numeric_limits<uint64_t>::max() - d) / 10 ? std::numeric_limits<uint64_t>::max() : *v * 10 + d;
  }
  return true;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

std::string http_date(int64_t unix_s) {
  const int64_t days = unix_s >= 0 ? unix_s / 86400 : -((-unix_s + 86399) / 86400);
  const int64_t tod = unix_s - days * 86400;
  const CivilDate d = civil_from_days(days);
  char out[40];
  std::snprintf(out, sizeof out, "%s, %02u %s %04lld %02d:%02d:%02d GMT", kDays[((days % 7) + 11) % 7], d.day,
                kMonths[d.month - 1], d.year, static_cast<int>(tod / 3600), static_cast<int>(tod / 60 % 60),
                static_cast<int>(tod % 60));
  return out;
}

std::optional<int64_t> parse_http_date(std::string_view s) {
  int day = 0, year = 0;
  // IMF-fixdate: Sun, 06 Nov 1994 08:49:37 GMT
  if (s.size() == 29 && s.substr(3, 2) == ", " && s.substr(25) == " GMT" && digits(s, 5, 2, &day) &&
      digits(s, 12, 4, &year) && s[7] == ' ' && s[11] == ' ' && s[16] == ' ')
    return unix_of(year, month_at(s, 8), day, time_of_day_at(s, 17));
  // asctime: Sun Nov  6 08:49:37 1994
  if (s.size() == 24 && s[3] == ' ' && s[7] == ' ' && s[10] == ' ' && s[19] == ' ' && digits(s, 8, 2, &day, true) &&
      digits(s, 20, 4, &year))
    return unix_of(year, month_at(s, 4), day, time_of_day_at(s, 11));
  // RFC 850: Sunday, 06-Nov-94 08:49:37 GMT; a two-digit year is taken as
  // the most recent past year ending so (section 5.6.7: never more than 50
  // years ahead; every file here is from after 1970).
  const size_t comma = s.find(", ");
  if (comma == std::string_view::npos || s.size() != comma + 24) return std::nullopt;
  const std::string_view r = s.substr(comma + 2);
  if (r[2] != '-' || r[6] != '-' || r[9] != ' ' || r.substr(18) != " GMT" || !digits(r, 0, 2, &day) ||
      !digits(r, 7, 2, &year))
    return std::nullopt;
  year += year < 70 ? 2000 : 1900;
  return unix_of(year, month_at(r, 3), day, time_of_day_at(r, 10));
}

RangeAnswer select_range(std::string_view value, uint64_t size, ByteRange* out) {
  const size_t eq = value.find('=');
  if (eq == std::string_view::npos) return RangeAnswer::kWhole;
  const std::string_view unit = trim(value.substr(0, eq));
  if (unit.size() != 5 || (unit[0] | 0x20) != 'b' || (unit[1] | 0x20) != 'y' || (unit[2] | 0x20) != 't' ||
      (unit[3] | 0x20) != 'e' || (unit[4] | 0x20) != 's')
    return RangeAnswer::kWhole;  // section 14.1: range units are case-insensitive; only bytes is known
  std::string_view list = value.substr(eq + 1);
  int specs = 0, satisfiable = 0;
  bool whole = false;  // a suffix of an empty file: satisfiable, but nothing to send but the whole
  while (!list.empty()) {
    const size_t comma = list.find(',');
    const std::string_view spec = trim(list.substr(0, comma));
    list = comma == std::string_view::npos ? std::string_view() : list.substr(comma + 1);
    if (spec.empty()) continue;  // section 5.6.1: empty list elements are allowed
    ++specs;
    const size_t dash = spec.find('-');
    if (dash == std::string_view::npos) return RangeAnswer::kWhole;
    uint64_t a = 0, b = 0;
    if (dash == 0) {  // suffix-range: the last b bytes
      if (!number(spec.substr(1), &b)) return RangeAnswer::kWhole;
      if (b == 0) continue;
      ++satisfiable;
      if (size == 0)
        whole = true;
      else
        *out = ByteRange{b >= size ? 0 : size - b, size - 1};
      continue;
    }
    if (!number(spec.substr(0, dash), &a)) return RangeAnswer::kWhole;
    const bool open = dash + 1 == spec.size();
    if (!open && !number(spec.substr(dash + 1), &b)) return RangeAnswer::kWhole;
    if (!open && b < a) return RangeAnswer::kWhole;  // section 14.1.2: invalid, the field is ignored
    if (a >= size) continue;
    ++satisfiable;
    *out = ByteRange{a, open || b >= size ? size - 1 : b};
  }
  if (specs == 0) return RangeAnswer::kWhole;
  if (satisfiable == 0) return RangeAnswer::kUnsatisfiable;
  return specs > 1 || whole ? RangeAnswer::kWhole : RangeAnswer::kPart;
}

bool etag_listed(std::string_view list, std::string_view etag, bool weak) {
  const bool etag_weak = etag.substr(0, 2) == "W/";
  const std::string_view opaque = etag_weak ? etag.substr(2) : etag;
  size_t i = 0;
  while (i < list.size()) {
    if (list[i] == ' ' || list[i] == '\t' || list[i] == ',') {
      ++i;
      continue;
    }
    bool is_weak = false;
    if (list.substr(i, 2) == "W/") {
      is_weak = true;
      i += 2;
    }
    if (i >= list.size() || list[i] != '"') return false;  // not an entity-tag: the list matches nothing
    const size_t close = list.find('"', i + 1);
    if (close == std::string_view::npos) return false;
    const std::string_view tag = list.substr(i, close - i + 1);
    if (tag == opaque && (weak || (!is_weak && !etag_weak))) return true;
    i = close + 1;
  }
  return false;
}

std::optional<std::string> percent_decode(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '%') {
      out += text[i];
      continue;
    }
    if (i + 2 >= text.size()) return std::nullopt;
    const int hi = hex_value(text[i + 1]), lo = hex_value(text[i + 2]);
    if (hi < 0 || lo < 0) return std::nullopt;
    out += static_cast<char>(hi * 16 + lo);
    i += 2;
  }
  return out;
}

std::string percent_encode_path(std::string_view path) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (const char ch : path) {
    const auto c = static_cast<unsigned char>(ch);
    if ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '.' ||
        c == '_' || c == '~' || c == '/') {
      out += ch;
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

std::string html_escape(std::string_view text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace fgmcal::details
