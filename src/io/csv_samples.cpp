#include "fgmcal/csv_samples.h"

#include <charconv>
#include <cmath>
#include <cstring>

#include "fgmcal/iso_time.h"
#include "fgmcal/line_fields.h"
#include "fgmcal/probe.h"

namespace fgmcal {
namespace {

using details::parse_double;
using details::trim_blanks;

bool to_int64(std::string_view s, long long* v) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && p == s.data() + s.size();
}

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char c = a[i];
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    if (c != b[i]) return false;
  }
  return true;
}

// A count: an integer, or a float with an integral value (numpy writes
// counts as -9.440000000000000000e+03). Returns false with `why` set.
bool to_count(std::string_view s, int32_t* out, const char** why) {
  long long v = 0;
  if (!to_int64(s, &v)) {
    double d = 0;
    if (!parse_double(s, &d) || !std::isfinite(d)) {
      *why = "not an integer count";
      return false;
    }
    if (d != std::floor(d)) {
      *why = "not an integral count";
      return false;
    }
    if (d < INT32_MIN || d > INT32_MAX) {
      *why = "count out of int32 range";
      return false;
    }
    v = static_cast<long long>(d);
  }
  if (v < INT32_MIN || v > INT32_MAX) {
    *why = "count out of int32 range";
    return false;
  }
  *out = static_cast<int32_t>(v);
  return true;
}

bool is_nan_text(std::string_view c) {
  return c.size() == 3 && (c[0] | 0x20) == 'n' && (c[1] | 0x20) == 'a' && (c[2] | 0x20) == 'n';
}

std::string shown(std::string_view s) {
  std::string r(s.substr(0, 40));
  if (s.size() > 40) r += "...";
  return "'" + r + "'";
}

}  // namespace

// The columns by name, in CsvColumns::Col order.
const char* const CsvColumns::kNames[kNumCols] = {"time",     "b1",          "b2",    "b3",
                                                  "datatype", "rate_hz",     "range", "mode",
                                                  "filter",   "spin_period", "probe", "sun_pulse_time"};

Result<CsvColumns> CsvColumns::parse(std::string_view header, const std::string& name) {
  CsvColumns c;
  header = trim_blanks(header);
  if (header.size() >= 3 && header.substr(0, 3) == "\xEF\xBB\xBF") header.remove_prefix(3);  // UTF-8 BOM
  size_t col = 0, pos = 0;
  while (true) {
    const size_t comma = header.find(',', pos);
    const std::string_view f =
        trim_blanks(header.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos));
    for (int k = 0; k < kNumCols; ++k) {
      if (iequals(f, kNames[k])) {
        if (c.index_[k] >= 0) return Status::parse_error(name + ":1: column '" + std::string(f) + "' appears twice");
        c.index_[k] = static_cast<int>(col);
      }
    }
    ++col;
    if (comma == std::string_view::npos) break;
    pos = comma + 1;
  }
  if (col > CsvColumns::kMaxColumns) {
    return Status::parse_error(name + ":1: header has " + std::to_string(col) + " columns; at most " +
                               std::to_string(CsvColumns::kMaxColumns) + " are supported");
  }
  for (int k = kTime; k <= kB3; ++k) {
    if (c.index_[k] < 0) {
      return Status::parse_error(name + ":1: header lacks required column '" + kNames[k] + "' (need time,b1,b2,b3)");
    }
  }
  c.ncols_ = col;
  return c;
}

// A data row's fields: parsing is split by what each part reads (the time,
// the counts, the acquisition state), all reporting through Row::bad.
struct CsvColumns::Row {
  const CsvColumns& cols;
  const std::string& name;
  size_t line_no;
  std::string_view f[kMaxColumns];
  // "<name>:<line>: ", built only for an error (a row parsed costs no allocation).
  std::string where() const { return name + ":" + std::to_string(line_no) + ": "; }
  std::string_view field(int k) const { return cols.index_[k] >= 0 ? f[cols.index_[k]] : std::string_view(); }
  Status bad(int k, const std::string& what) const {
    return Status::parse_error(where() + "column '" + kNames[k] + "': " + what + " " + shown(field(k)));
  }
};

Status CsvColumns::parse_time(const Row& r, CsvSample* s) const {
  const std::string_view tf = r.field(kTime);
  if (!parse_double(tf, &s->time)) {
    const auto iso = parse_iso_time(tf);
    if (!iso) return r.bad(kTime, "not a unix time or ISO time");
    s->time = *iso;
  }
  if (!std::isfinite(s->time)) return r.bad(kTime, "not finite");
  if (std::fabs(s->time) >= 1e11) {
    // Not unix seconds (1e11 s is the year 5138): say what it looks like.
    const double a = std::fabs(s->time);
    const char* unit = a < 1e14   ? "milliseconds"
                       : a < 1e17 ? "microseconds"
                                  : "nanoseconds (CDF TT2000, nanoseconds since J2000, or unix ns)";
    return r.bad(kTime, std::string("is not unix seconds (beyond the year 5000); it looks like ") + unit +
                            ": convert the column to unix seconds UTC");
  }
  // The phase reference: empty or NaN is "none" (no DSL, GSE, GSM or spin fit for the row). Any
  // pulse of the same spin sequence serves (the phase is periodic), so one after the row is no error.
  const std::string_view sp = r.field(kSun);
  if (!sp.empty() && !is_nan_text(sp)) {
    if (!parse_double(sp, &s->sun_pulse_time) || !std::isfinite(s->sun_pulse_time))
      return r.bad(kSun, "not a unix time");
  }
  return Status::ok();
}

Status CsvColumns::parse_counts(const Row& r, CsvSample* s) const {
  for (int k = kB1; k <= kB3; ++k) {
    // An empty or NaN count (what numpy writes for a missing value) is a
    // missing sample: kept as a NaN row, not a stopped run.
    const std::string_view c = r.field(k);
    if (c.empty() || is_nan_text(c)) {
      s->missing = true;
      s->b[k - kB1] = 0;
      continue;
    }
    const char* why = "";
    if (!to_count(c, &s->b[k - kB1], &why)) return r.bad(k, why);
  }
  return Status::ok();
}

Status CsvColumns::parse_state(const Row& r, const CsvDefaults& d, SampleParams* p) const {
  if (!r.field(kProbe).empty()) {
    const int probe = probe_index(r.field(kProbe));
    if (probe < 0) return r.bad(kProbe, "not tha..the");
    if (d.probe >= 0 && probe != d.probe) {
      return r.bad(kProbe, std::string("differs from the cal file's probe ") + kProbeNames[d.probe] + ":");
    }
  }
  if (!r.field(kType).empty()) {
    const auto t = parse_data_type(r.field(kType));
    if (!t) return r.bad(kType, "not fgl, fgh or fge");
    p->type = *t;
  }
  if (Status st = parse_rate(r, d, p); !st.is_ok()) return st;
  auto small = [&](int k, long long maxv, uint8_t* out) -> bool {
    if (r.field(k).empty()) return true;
    long long v;
    if (!to_int64(r.field(k), &v) || v < 0 || v > maxv) return false;
    *out = static_cast<uint8_t>(v);
    return true;
  };
  uint8_t range = 8;
  if (!small(kRange, 15, &range)) return r.bad(kRange, "not an integer 0..15");
  p->range[0] = p->range[1] = p->range[2] = range;
  if (!small(kMode, 3, &p->mode)) return r.bad(kMode, "not an integer 0..3");
  if (!small(kFilter, 3, &p->filter)) return r.bad(kFilter, "not an integer 0..3");
  if (!r.field(kSpin).empty()) {
    if (!parse_double(r.field(kSpin), &p->spin_period) ||
        !(p->spin_period == 0.0 || valid_spin_period(p->spin_period))) {
      return r.bad(kSpin, "not a spin period of 0.5..60 s (0 or empty: the cal record's)");
    }
  }
  return Status::ok();
}

Status CsvColumns::parse_rate(const Row& r, const CsvDefaults& d, SampleParams* p) const {
  p->rate_hz = 0.0;
  if (!r.field(kRate).empty()) {
    if (!parse_double(r.field(kRate), &p->rate_hz) || !std::isfinite(p->rate_hz) || !(p->rate_hz > 0.0)) {
      return r.bad(kRate, "not a rate > 0 Hz");
    }
  }
  if (p->rate_hz == 0.0) {
    if (p->type == DataType::kFgl) {
      if (!(d.rate_hz > 0.0)) {
        return Status::parse_error(r.where() + "no sample rate for fgl data (give a rate_hz column value or --rate)");
      }
      p->rate_hz = d.rate_hz;
    } else {
      p->rate_hz = sample_rate_for(p->type, 0);
    }
  }
  // FGH is always 128 Hz and FGE 8 Hz (the document and the mission's code);
  // another rate claimed for them is an input error, not a rate to calibrate at.
  if (!valid_sample_rate(p->type, p->rate_hz)) {
    return r.bad(kRate, std::string(data_type_name(p->type)) + " is " +
                            (p->type == DataType::kFgh   ? "always 128 Hz"
                             : p->type == DataType::kFge ? "always 8 Hz"
                                                         : "4..512 Hz in powers of two") +
                            ", not");
  }
  return Status::ok();
}

Status CsvColumns::parse_row(std::string_view row, const CsvDefaults& d, const std::string& name, size_t line_no,
                             CsvSample* out, StateCache* cache) const {
  Row r{*this, name, line_no, {}};
  // Fields beyond the header's count are only counted (the row is then
  // rejected), so kMaxColumns bounds every index used below. One pass over
  // the characters: a search call per field cost more than the fields.
  size_t n = 0;
  const char* f = row.data();
  const char* const e = row.data() + row.size();
  for (const char* c = f;; ++c) {
    if (c == e || *c == ',') {
      if (n < kMaxColumns) r.f[n] = trim_blanks(std::string_view(f, static_cast<size_t>(c - f)));
      ++n;
      if (c == e) break;
      f = c + 1;
    }
  }
  if (n != ncols_) {
    return Status::parse_error(r.where() + "expected " + std::to_string(ncols_) + " fields, found " +
                               std::to_string(n));
  }
  *out = CsvSample{};
  if (Status st = parse_time(r, out); !st.is_ok()) return st;
  if (Status st = parse_counts(r, out); !st.is_ok()) return st;
  static constexpr Col kState[7] = {kProbe, kType, kRate, kRange, kMode, kFilter, kSpin};
  if (cache && cache->valid) {
    bool same = true;
    for (int k = 0; k < 7 && same; ++k) same = r.field(kState[k]) == cache->text[k];
    if (same) {
      out->params = cache->params;
      return Status::ok();
    }
  }
  if (Status st = parse_state(r, d, &out->params); !st.is_ok()) return st;
  if (cache) {
    for (int k = 0; k < 7; ++k) cache->text[k] = r.field(kState[k]);
    cache->params = out->params;
    cache->valid = true;
  }
  return Status::ok();
}

}  // namespace fgmcal
