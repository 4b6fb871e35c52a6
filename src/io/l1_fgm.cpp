#include "fgmcal/l1_fgm.h"

#include <cmath>
#include <cstring>

#include "fgmcal/probe.h"

namespace fgmcal {
namespace {

Status error(const cdf::CdfFile& f, const std::string& var, const std::string& what) {
  return Status::parse_error(f.name() + ": " + var + ": " + what);
}

// A sample or header time: unix seconds, as the CSV reader requires them
// (finite, and below 1e11 s, the year 5138: anything beyond is another unit
// or garbage, which would send the time-driven steps far off).
Status check_time(const cdf::CdfFile& f, const std::string& var, size_t record, double t) {
  if (!std::isfinite(t)) return error(f, var, "record " + std::to_string(record) + " is not finite");
  if (std::fabs(t) >= 1e11)
    return error(
        f, var,
        "record " + std::to_string(record) + " is " + std::to_string(t) + ", not unix seconds (beyond the year 5000)");
  return Status::ok();
}

bool integer_type(int32_t t) {
  return t == 1 || t == 2 || t == 4 || t == 8 || t == 11 || t == 12 || t == 14 || t == 41;
}

// A variable that must exist with `per_record` values per record.
Result<cdf::Values> read_var(const cdf::CdfFile& f, const std::string& name, uint64_t per_record) {
  const cdf::Variable* v = f.find(name);
  if (!v) return error(f, name, "missing (the L1 layout needs it beside the counts)");
  if (v->values_per_record() != per_record)
    return error(f, name,
                 std::to_string(v->values_per_record()) + " values per record, not " + std::to_string(per_record));
  if (!v->record_varying) return error(f, name, "not record-varying");
  return f.read(*v);
}

// Counts: integral values only (the loader reads LONG, thm_cal_fgm.pro L373-374).
Status take_counts(const cdf::CdfFile& f, const std::string& name, const cdf::Values& c, L1Series* s) {
  const bool ints = integer_type(c.var->type);
  for (size_t j = 0; j < s->rows.size(); ++j) {
    CsvSample& r = s->rows[j];
    for (size_t k = 0; k < 3; ++k) {
      if (ints) {
        const int64_t x = c.as_int64(3 * j + k);
        if (x < INT32_MIN || x > INT32_MAX)
          return error(f, name, "record " + std::to_string(j) + ": count out of range");
        r.b[k] = static_cast<int32_t>(x);
        continue;
      }
      const double x = c.as_double(3 * j + k);
      if (std::isnan(x)) {
        r.missing = true;
        r.b[k] = 0;
      } else if (x != std::floor(x) || std::fabs(x) > 2147483647.0) {
        return error(f, name, "record " + std::to_string(j) + ": count " + std::to_string(x) + " is not an integer");
      } else {
        r.b[k] = static_cast<int32_t>(x);
      }
    }
  }
  return Status::ok();
}

Status take_headers(const cdf::CdfFile& f, const std::string& name, const cdf::Values& h, const cdf::Values& ht,
                    L1Series* s) {
  const size_t n = h.bytes.size() / 16;
  if (cdf::type_size(h.var->type) != 1)
    return error(f, name, "not 1-byte values (" + cdf::type_name(h.var->type) + ")");
  if (ht.elements() != n)
    return error(f, name + "_time", std::to_string(ht.elements()) + " records for " + std::to_string(n) + " headers");
  if (n == 0 && !s->rows.empty())
    return error(f, name, "no packet headers for " + std::to_string(s->rows.size()) + " samples");
  s->headers.resize(n);
  s->header_times.resize(n);
  for (size_t i = 0; i < n; ++i) {
    std::memcpy(s->headers[i].data(), h.bytes.data() + 16 * i, 16);
    s->header_times[i] = ht.as_double(i);
    if (Status st = check_time(f, name + "_time", i, s->header_times[i]); !st.is_ok()) return st;
  }
  return Status::ok();
}

// The mission's header rule (see the header), then each row's state from its header.
void apply_headers(L1Series* s) {
  const size_t nh = s->headers.size();
  size_t i = 0;
  s->header_of_row.resize(s->rows.size());
  for (size_t j = 0; j < s->rows.size(); ++j) {
    CsvSample& r = s->rows[j];
    while (r.time > s->header_times[i] && i < nh - 1) ++i;
    s->header_of_row[j] = static_cast<uint32_t>(i);
    const FgmHeader h = *FgmHeader::decode(s->headers[i]);
    r.params.type = s->type;
    r.params.rate_hz = sample_rate_for(s->type, h.rate_code);
    for (int k = 0; k < 3; ++k) r.params.range[k] = h.range[k];
    // FGE: filter 0 (thm_cal_fgm.pro L399-407). Its mode bits are kept, as
    // the daemon keeps a frame header's: the profile decides (spedas
    // calibrates FGE whatever its mode, L410; seed follows the document).
    r.params.mode = h.mode;
    r.params.filter = s->type == DataType::kFge ? 0 : h.filter_mode;
    r.params.spin_period = 0.0;  // the cal record's: an L1 file has no spin period
  }
}

Result<L1Series> read_type(const cdf::CdfFile& f, const std::string& probe, DataType type) {
  const std::string base = probe + "_" + data_type_name(type);
  L1Series s;
  s.type = type;
  auto counts = read_var(f, base, 3);
  if (!counts.is_ok()) return counts.status();
  if (cdf::type_size(counts.value().var->type) == 0 || counts.value().var->type == 51 ||
      counts.value().var->type == 52 || counts.value().var->type == 31 || counts.value().var->type == 32 ||
      counts.value().var->type == 33)
    return error(f, base, "counts of type " + cdf::type_name(counts.value().var->type));
  auto times = read_var(f, base + "_time", 1);
  if (!times.is_ok()) return times.status();
  const size_t n = counts.value().elements() / 3;
  if (times.value().elements() != n)
    return error(
        f, base + "_time",
        std::to_string(times.value().elements()) + " records for " + std::to_string(n) + " samples in " + base);
  s.rows.resize(n);
  for (size_t j = 0; j < n; ++j) {
    const double t = times.value().as_double(j);
    if (Status st = check_time(f, base + "_time", j, t); !st.is_ok()) return st;
    s.rows[j].time = t;
  }
  if (Status st = take_counts(f, base, counts.value(), &s); !st.is_ok()) return st;
  auto hed = read_var(f, base + "_hed", 16);
  if (!hed.is_ok()) return hed.status();
  auto hed_time = read_var(f, base + "_hed_time", 1);
  if (!hed_time.is_ok()) return hed_time.status();
  if (Status st = take_headers(f, base + "_hed", hed.value(), hed_time.value(), &s); !st.is_ok()) return st;
  if (n > 0) apply_headers(&s);
  return s;
}

}  // namespace

std::string probe_from_l1_name(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const std::string leaf = slash == std::string::npos ? path : path.substr(slash + 1);
  if (leaf.size() < 11 || leaf.compare(3, 8, "_l1_fgm_") != 0) return "";
  const std::string p = leaf.substr(0, 3);
  return probe_index(p) >= 0 ? p : "";
}

Result<std::vector<L1Series>> read_l1_fgm(const cdf::CdfFile& f, const std::string& probe,
                                          std::optional<DataType> only) {
  std::vector<L1Series> out;
  for (DataType t : {DataType::kFgl, DataType::kFgh, DataType::kFge}) {
    if (only && *only != t) continue;
    const std::string base = probe + "_" + data_type_name(t);
    if (!only && !f.find(base)) continue;
    auto s = read_type(f, probe, t);
    if (!s.is_ok()) return s.status();
    out.push_back(std::move(s.value()));
  }
  if (out.empty())
    return Status::not_found(f.name() + ": no FGM data for " + probe + " (none of " + probe + "_fgl, " + probe +
                             "_fgh, " + probe + "_fge)");
  return out;
}

}  // namespace fgmcal
