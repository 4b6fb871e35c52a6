#include "fgmcal/attitude_file.h"

#include <cstdio>
#include <span>
#include <vector>

#include "fgmcal/cdf.h"
#include "fgmcal/interpol.h"

namespace fgmcal {
namespace {

// The one variable whose name ends in `suffix` (th?_spinras, ...).
Result<const cdf::Variable*> find_suffix(const cdf::CdfFile& f, const std::string& suffix) {
  const cdf::Variable* found = nullptr;
  for (const cdf::Variable& v : f.variables()) {
    if (v.name.size() == 3 + suffix.size() && v.name.compare(3, suffix.size(), suffix) == 0) {
      if (found) return Status::parse_error(f.name() + ": both " + found->name + " and " + v.name);
      found = &v;
    }
  }
  if (!found)
    return Status::not_found(f.name() + ": th?" + suffix + ": missing (a state CDF holds th?_spinras, th?_spindec)");
  return found;
}

Result<std::vector<double>> doubles(const cdf::CdfFile& f, const cdf::Variable& v) {
  if (v.values_per_record() != 1) return Status::parse_error(f.name() + ": " + v.name + ": not a scalar per record");
  if (v.type == 51 || v.type == 52 || v.type == 32)
    return Status::parse_error(f.name() + ": " + v.name + ": " + cdf::type_name(v.type) + " is not a number");
  auto vals = f.read(v);
  if (!vals.is_ok()) return vals.status();
  std::vector<double> out(vals.value().elements());
  for (size_t i = 0; i < out.size(); ++i) out[i] = vals.value().as_double(i);
  return out;
}

// apply_spinaxis_corrections.pro: INTERPOL between the correction's times,
// held at the first value before them and at the last from the last on.
double held_interpol(const std::vector<double>& x, const std::vector<double>& v, double t) {
  if (x.size() < 2 || t < x.front()) return v.front();
  if (t >= x.back()) return v.back();
  const size_t s = interpol_segment(x.size(), t, [&](size_t k) { return x[k]; });
  return interpol_linear(t, x[s], x[s + 1], v[s], v[s + 1]);
}

Result<Attitude> from_state_cdf(const std::string& path) {
  auto f = cdf::CdfFile::open(path);
  if (!f.is_ok()) return f.status();
  const cdf::CdfFile& file = f.value();
  auto ras = find_suffix(file, "_spinras");
  if (!ras.is_ok()) return ras.status();
  auto dec = find_suffix(file, "_spindec");
  if (!dec.is_ok()) return dec.status();
  std::string time_name = ras.value()->name.substr(0, 3) + "_state_time";
  if (auto dt = file.var_attr(*ras.value(), "DEPEND_TIME"); dt && dt->text()) time_name = *dt->text();
  const cdf::Variable* tv = file.find(time_name);
  if (!tv) return Status::not_found(path + ": " + time_name + ": missing (the times of " + ras.value()->name + ")");
  auto t = doubles(file, *tv);
  if (!t.is_ok()) return t.status();
  auto r = doubles(file, *ras.value());
  if (!r.is_ok()) return r.status();
  auto d = doubles(file, *dec.value());
  if (!d.is_ok()) return d.status();
  if (r.value().size() != t.value().size() || d.value().size() != t.value().size())
    return Status::parse_error(path + ": " + ras.value()->name + " (" + std::to_string(r.value().size()) + "), " +
                               dec.value()->name + " (" + std::to_string(d.value().size()) + ") and " + time_name +
                               " (" + std::to_string(t.value().size()) + ") disagree in records");
  std::vector<Attitude::Row> rows(t.value().size());
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = {t.value()[i], r.value()[i], d.value()[i]};
  // th?_spinras_correction / th?_spindec_correction: corrected = raw - interpolated correction.
  for (const auto& [suffix, field] :
       {std::pair{"_spinras_correction", &Attitude::Row::ra}, std::pair{"_spindec_correction", &Attitude::Row::dec}}) {
    const std::string name = ras.value()->name.substr(0, 3) + suffix;
    const cdf::Variable* cv = file.find(name);
    if (!cv) continue;
    std::string ct_name = ras.value()->name.substr(0, 3) + "_spin_corr_time";
    if (auto dt = file.var_attr(*cv, "DEPEND_TIME"); dt && dt->text()) ct_name = *dt->text();
    const cdf::Variable* ctv = file.find(ct_name);
    if (!ctv) return Status::not_found(path + ": " + ct_name + ": missing (the times of " + name + ")");
    auto ct = doubles(file, *ctv);
    if (!ct.is_ok()) return ct.status();
    auto cval = doubles(file, *cv);
    if (!cval.is_ok()) return cval.status();
    if (ct.value().size() != cval.value().size() || ct.value().empty())
      return Status::parse_error(path + ": " + name + " and " + ct_name + " disagree in records (or are empty)");
    for (Attitude::Row& row : rows) row.*field -= held_interpol(ct.value(), cval.value(), row.time);
  }
  return Attitude::from_rows(std::move(rows), path + ": " + ras.value()->name);
}

}  // namespace

Result<Attitude> load_attitude_file(const std::string& path) {
  if (cdf::file_looks_like_cdf(path)) return from_state_cdf(path);
  const bool cdf_name = path.size() > 4 && (path.compare(path.size() - 4, 4, ".cdf") == 0 ||
                                            path.compare(path.size() - 4, 4, ".CDF") == 0);
  if (cdf_name) return Status::parse_error(path + ": not a CDF file (its first bytes are not a CDF's magic number)");
  return Attitude::load(path);
}

}  // namespace fgmcal
