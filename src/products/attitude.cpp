// The spin-axis attitude file and its interpolation to sample times.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>

#include "fgmcal/coordinates.h"
#include "fgmcal/interpol.h"
#include "fgmcal/iso_time.h"
#include "fgmcal/line_fields.h"

namespace fgmcal {
namespace {

using details::trim_blanks;

bool parse_number(std::string_view tok, double* out) {
  return details::parse_double(tok, out) && std::isfinite(*out);
}

bool parse_time(std::string_view tok, double* out) {
  if (parse_number(tok, out)) return true;
  const auto iso = parse_iso_time(tok);
  if (!iso) return false;
  *out = *iso;
  return true;
}

// Splits "a,b,c" into exactly three trimmed fields.
bool three_fields(std::string_view line, std::array<std::string_view, 3>* f) {
  for (size_t i = 0; i < 3; ++i) {
    const size_t comma = line.find(',');
    if ((comma == std::string_view::npos) != (i == 2)) return false;
    (*f)[i] = trim_blanks(line.substr(0, comma));
    if (comma != std::string_view::npos) line.remove_prefix(comma + 1);
  }
  return true;
}

}  // namespace

Result<Attitude> Attitude::parse(std::string_view text, const std::string& source) {
  Attitude a;
  bool header = false;
  size_t line_no = 0;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // a UTF-8 BOM
  while (!text.empty()) {
    const size_t nl = text.find('\n');
    const std::string_view line = trim_blanks(text.substr(0, nl));
    text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
    ++line_no;
    if (line.empty() || line.front() == '#') continue;
    const std::string where = source + ":" + std::to_string(line_no) + ": ";
    std::array<std::string_view, 3> f;
    if (!three_fields(line, &f)) return Status::parse_error(where + "expected 3 comma-separated fields");
    if (!header) {
      if (f[0] != "time" || f[1] != "spinras" || f[2] != "spindec")
        return Status::parse_error(where + "expected the header time,spinras,spindec");
      header = true;
      continue;
    }
    Row r{};
    if (!parse_time(f[0], &r.time) || !(std::fabs(r.time) < 1e11))
      return Status::parse_error(where + "time is neither unix seconds nor ISO-8601");
    if (!parse_number(f[1], &r.ra)) return Status::parse_error(where + "spinras is not a finite number");
    if (!parse_number(f[2], &r.dec) || r.dec < -90.0 || r.dec > 90.0)
      return Status::parse_error(where + "spindec is not a declination in [-90, 90] degrees");
    if (!a.rows_.empty() && !(r.time > a.rows_.back().time))
      return Status::parse_error(where + "time does not increase");
    // Unwrapped: the nearest turn to the previous row's right ascension.
    if (!a.rows_.empty()) r.ra -= 360.0 * std::round((r.ra - a.rows_.back().ra) / 360.0);
    a.rows_.push_back(r);
  }
  if (!header) return Status::parse_error(source + ": empty (expected the header time,spinras,spindec)");
  if (a.rows_.size() < 2) return Status::parse_error(source + ": at least two rows are needed to interpolate");
  return a;
}

Result<Attitude> Attitude::from_rows(std::vector<Row> rows, const std::string& source) {
  Attitude a;
  for (size_t i = 0; i < rows.size(); ++i) {
    Row r = rows[i];
    const std::string where = source + ": row " + std::to_string(i) + ": ";
    if (!std::isfinite(r.time) || !std::isfinite(r.ra) || !std::isfinite(r.dec))
      return Status::parse_error(where + "not finite");
    if (r.dec < -90.0 || r.dec > 90.0) return Status::parse_error(where + "spindec is not in [-90, 90] degrees");
    if (!a.rows_.empty() && !(r.time > a.rows_.back().time))
      return Status::parse_error(where + "time does not increase");
    if (!a.rows_.empty()) r.ra -= 360.0 * std::round((r.ra - a.rows_.back().ra) / 360.0);
    a.rows_.push_back(r);
  }
  if (a.rows_.size() < 2) return Status::parse_error(source + ": at least two rows are needed to interpolate");
  return a;
}

Result<Attitude> Attitude::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::not_found(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Status::io_error(path + ": read failed");
  return parse(ss.str(), path);
}

std::array<double, 2> Attitude::at(double t) const {
  const size_t s = interpol_segment(rows_.size(), t, [&](size_t k) { return rows_[k].time; });
  const Row& a = rows_[s];
  const Row& b = rows_[s + 1];
  return {interpol_linear(t, a.time, b.time, a.ra, b.ra), interpol_linear(t, a.time, b.time, a.dec, b.dec)};
}

std::array<double, 2> Attitude::knots_around(double t) const {
  const auto after = std::upper_bound(rows_.begin(), rows_.end(), t, [](double u, const Row& r) { return u < r.time; });
  constexpr double kInf = std::numeric_limits<double>::infinity();
  return {after == rows_.begin() ? -kInf : std::prev(after)->time, after == rows_.end() ? kInf : after->time};
}

}  // namespace fgmcal
