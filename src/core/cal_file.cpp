#include "fgmcal/cal_file.h"

#include <Eigen/LU>
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "fgmcal/line_fields.h"
#include "fgmcal/cal_math.h"
#include "fgmcal/check.h"
#include "fgmcal/iso_time.h"

namespace fgmcal {
namespace {

// Parses a whole token as a finite double. The document's en-dash (U+2013)
// and the Unicode minus (U+2212) stand for '-'; a leading '+' is allowed.
bool parse_number(std::string_view tok, double* out) {
  std::string buf;
  if (tok.size() >= 3 && static_cast<unsigned char>(tok[0]) == 0xE2 &&
      ((static_cast<unsigned char>(tok[1]) == 0x80 && static_cast<unsigned char>(tok[2]) == 0x93) ||
       (static_cast<unsigned char>(tok[1]) == 0x88 && static_cast<unsigned char>(tok[2]) == 0x92))) {
    buf.resize(tok.size() - 2);
    buf[0] = '-';
    for (size_t i = 3; i < tok.size(); ++i) buf[i - 2] = tok[i];
    tok = buf;
  } else if (!tok.empty() && tok[0] == '+') {
    tok.remove_prefix(1);
    if (!tok.empty() && (tok[0] == '-' || tok[0] == '+')) return false;
  }
  if (tok.empty()) return false;
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
  if (ec != std::errc() || ptr != tok.data() + tok.size()) return false;
  *out = v;
  return true;
}

std::string quote(std::string_view tok) {
  std::string s(tok.substr(0, 40));
  if (tok.size() > 40) s += "...";
  return "'" + s + "'";
}

}  // namespace

Result<CalFile> CalFile::parse(std::string_view text, std::string name, CalParseOptions opts) {
  const int probe = opts.probe >= 0 ? opts.probe : probe_from_cal_file_name(name);
  static const char* const kNames[] = {"time", "Ox",  "Oy",  "Oz",  "m00", "m01",         "m02",          "m10",
                                       "m11",  "m12", "m20", "m21", "m22", "spin_period", "bz_intercept", "bz_slope"};
  std::vector<CalRecord> records;
  std::vector<std::string_view> toks;
  toks.reserve(20);
  const Status st = details::for_each_line(text, [&](std::string_view line, size_t line_no) -> Status {
    const std::string where = name + ":" + std::to_string(line_no) + ": ";
    toks.clear();
    details::for_each_field(line, [&toks](std::string_view f) { toks.push_back(f); });
    if (toks.empty() || toks[0][0] == '#') return Status::ok();
    if (toks.size() != 14 && toks.size() != 16) {
      return Status::parse_error(where + "expected 14 or 16 tokens, found " + std::to_string(toks.size()) +
                                 (toks.size() < 14 ? " (too few)" : " (too many)"));
    }
    CalRecord r;
    const auto t = parse_iso_time(toks[0]);
    if (!t) return Status::parse_error(where + "unparsable time (token 1 " + quote(toks[0]) + ")");
    r.time = *t;
    double v[16];
    for (size_t k = 1; k < toks.size(); ++k) {
      if (!parse_number(toks[k], &v[k])) {
        return Status::parse_error(where + kNames[k] + " is not a number (token " + std::to_string(k + 1) + " " +
                                   quote(toks[k]) + ")");
      }
      if (!std::isfinite(v[k])) {
        return Status::parse_error(where + kNames[k] + " is not finite (token " + std::to_string(k + 1) + " " +
                                   quote(toks[k]) + ")");
      }
    }
    r.offset = Eigen::Vector3d(v[1], v[2], v[3]);
    for (int rr = 0; rr < 3; ++rr)
      for (int c = 0; c < 3; ++c) r.matrix(rr, c) = v[4 + 3 * rr + c];
    r.spin_period = v[13];
    if (!valid_spin_period(r.spin_period)) {
      return Status::parse_error(where + "spin period must be 0.5..60 s (token 14 " + quote(toks[13]) + ")");
    }
    if (toks.size() == 16 && opts.bz_drift_probe_e_only && probe < 0) {
      return Status::parse_error(where +
                                 "16-token record (probe-E Bz drift) in a cal file of unknown probe: name it "
                                 "th?_fgmcal.txt or give the probe (--probe)");
    }
    // The mission reads tokens 14-15 for probe E only; elsewhere the line is a 14-token record.
    if (toks.size() == 16 && (!opts.bz_drift_probe_e_only || probe == kProbeE)) {
      r.bz_intercept = v[14];
      r.bz_slope = v[15];
      r.has_bz_drift = true;
    }
    const double det = r.matrix.determinant();
    const double scale = r.matrix.row(0).norm() * r.matrix.row(1).norm() * r.matrix.row(2).norm();
    if (!(std::abs(det) > 1e-9 * scale) || !(scale > 0.0)) {
      return Status::parse_error(where + "singular calibration matrix (det " + format_double(det) + ", tokens 5-13)");
    }
    if (!records.empty() && !(r.time > records.back().time)) {
      return Status::parse_error(where + "time not strictly increasing (token 1 " + quote(toks[0]) +
                                 " is not after the previous record " + format_iso_time(records.back().time) + ")");
    }
    records.push_back(r);
    return Status::ok();
  });
  if (!st.is_ok()) return st;
  if (records.empty()) return Status::parse_error(name + ": no calibration records");
  CalFile f;
  f.records_ = std::move(records);
  f.name_ = std::move(name);
  f.probe_ = probe;
  return f;
}

Result<CalFile> CalFile::load(const std::string& path, CalParseOptions opts) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::io_error(path + ": cannot open cal file: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Status::io_error(path + ": read error");
  return parse(ss.str(), path, opts);
}

CalFile CalFile::from_records(std::vector<CalRecord> records, std::string name, int probe) {
  FGMCAL_DCHECK(!records.empty(), "from_records() without records");
  FGMCAL_DCHECK(
      std::adjacent_find(records.begin(), records.end(),
                         [](const CalRecord& a, const CalRecord& b) { return !(a.time < b.time); }) == records.end(),
      "from_records() with times not strictly increasing");
  CalFile f;
  f.records_ = std::move(records);
  f.name_ = std::move(name);
  f.probe_ = probe >= 0 ? probe : probe_from_cal_file_name(f.name_);
  return f;
}

size_t CalFile::select(double t) const {
  FGMCAL_DCHECK(!records_.empty(), "select() on an empty CalFile");
  // upper_bound: first record with time > t; the one before it is in force.
  const auto it =
      std::upper_bound(records_.begin(), records_.end(), t, [](double tt, const CalRecord& r) { return tt < r.time; });
  if (it == records_.begin()) return 0;
  return static_cast<size_t>(it - records_.begin()) - 1;
}

double CalFile::next_change(size_t index) const {
  if (index + 1 < records_.size()) return records_[index + 1].time;
  return std::numeric_limits<double>::infinity();
}

double CalFile::bz_correction(size_t index, double t) const {
  const CalRecord& r = records_[index];
  if (!r.has_bz_drift) return 0.0;
  // After the last record the mission holds that record's intercept; before
  // the first it applies the first record's whole formula (thm_cal_fgm.pro:
  // the record in force there is the first, slope included).
  if (index + 1 >= records_.size() && t > r.time) return r.bz_intercept;
  return r.bz_intercept + r.bz_slope * (t - r.time) / 3600.0;
}

std::string format_cal_record(const CalRecord& r) {
  // append() rather than operator+: GCC 12 -Wrestrict false positive (PR105329).
  std::string s = format_iso_time(r.time);
  auto put = [&s](double v) {
    s.push_back(' ');
    s.append(format_double(v));
  };
  for (int i = 0; i < 3; ++i) put(r.offset[i]);
  for (int rr = 0; rr < 3; ++rr)
    for (int c = 0; c < 3; ++c) put(r.matrix(rr, c));
  put(r.spin_period);
  if (r.has_bz_drift) {
    put(r.bz_intercept);
    put(r.bz_slope);
  }
  return s;
}

std::string CalFile::to_text() const {
  std::string out;
  for (const CalRecord& r : records_) out += format_cal_record(r) + "\n";
  return out;
}

}  // namespace fgmcal
