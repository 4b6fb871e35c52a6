#include "fgmcal/state_cdf.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <optional>

#include "fgmcal/cdf.h"

namespace fgmcal {
namespace {

// One numeric scalar-per-record variable as doubles; nullopt when absent.
struct Column {
  std::vector<double> v;
  bool single = false;  // CDF_FLOAT / CDF_REAL4
};

Result<std::optional<Column>> column(const cdf::CdfFile& f, const std::string& name) {
  const cdf::Variable* v = f.find(name);
  if (!v) return std::optional<Column>();
  if (v->values_per_record() != 1) return Status::parse_error(f.name() + ": " + name + ": not a scalar per record");
  if (v->type == 51 || v->type == 52 || v->type == 32)
    return Status::parse_error(f.name() + ": " + name + ": " + cdf::type_name(v->type) + " is not a number");
  auto vals = f.read(*v);
  if (!vals.is_ok()) return vals.status();
  Column c;
  c.single = v->type == 21 || v->type == 44;
  c.v.resize(vals.value().elements());
  for (size_t i = 0; i < c.v.size(); ++i) c.v[i] = vals.value().as_double(i);
  return std::optional<Column>(std::move(c));
}

// The times of `var`: its DEPEND_TIME, else `fallback`.
Result<std::optional<Column>> times_of(const cdf::CdfFile& f, const std::string& var, const std::string& fallback) {
  std::string name = fallback;
  if (const cdf::Variable* v = f.find(var))
    if (auto dt = f.var_attr(*v, "DEPEND_TIME"); dt && dt->text()) name = *dt->text();
  auto t = column(f, name);
  if (t.is_ok() && !t.value() && f.find(var))
    return Status::not_found(f.name() + ": " + name + ": missing (the times of " + var + ")");
  return t;
}

// One model (prefix th?_spin_ or th?_spin_ecl_) of one file. Absent tend: an empty model.
Status read_model(const cdf::CdfFile& f, const std::string& prefix, bool required, SpinSegmentRecords* out) {
  const std::string tend_name = prefix + "tend";
  auto t1 = times_of(f, tend_name, prefix + "time");
  if (!t1.is_ok()) return t1.status();
  auto tend = column(f, tend_name);
  if (!tend.is_ok()) return tend.status();
  if (!tend.value()) {
    if (required)
      return Status::not_found(f.name() + ": " + tend_name + ": missing (not a state CDF with a spin model)");
    return Status::ok();
  }
  const size_t n = tend.value()->v.size();
  if (!t1.value() || t1.value()->v.size() != n)
    return Status::parse_error(f.name() + ": " + tend_name + ": " + std::to_string(n) + " records, its times " +
                               std::to_string(t1.value() ? t1.value()->v.size() : 0));
  // Within a file the segments follow each other; across files they are sorted when merged.
  for (size_t k = 1; k < n; ++k)
    if (!(t1.value()->v[k] > t1.value()->v[k - 1]))
      return Status::parse_error(f.name() + ": " + prefix + "time: segments out of order (record " + std::to_string(k) +
                                 " does not start after record " + std::to_string(k - 1) + ")");
  SpinSegmentRecords r;
  r.t1 = std::move(t1.value()->v);
  r.t2 = std::move(tend.value()->v);
  struct Want {
    const char* name;
    std::vector<double>* d;
    std::vector<int64_t>* i;
    bool optional;
  };
  std::vector<double> nspins, npts, segflags;
  const Want wants[] = {{"spinper", &r.spinper, nullptr, false},
                        {"c", &r.c, nullptr, false},
                        {"phaserr", &r.phaserr, nullptr, false},
                        {"nspins", &nspins, &r.nspins, false},
                        {"npts", &npts, &r.npts, false},
                        {"maxgap", &r.maxgap, nullptr, false},
                        {"initial_delta_phi", &r.initial_delta_phi, nullptr, true},
                        {"idpu_spinper", &r.idpu_spinper, nullptr, true},
                        {"segflags", &segflags, &r.segflags, true}};
  bool all_eclipse_vars = true;
  for (const Want& w : wants) {
    auto c = column(f, prefix + w.name);
    if (!c.is_ok()) return c.status();
    if (!c.value()) {
      if (!w.optional)
        return Status::not_found(f.name() + ": " + prefix + w.name + ": missing (a spin model variable)");
      all_eclipse_vars = false;
      continue;
    }
    if (c.value()->v.size() != n)
      return Status::parse_error(f.name() + ": " + prefix + w.name + ": " + std::to_string(c.value()->v.size()) +
                                 " records, " + tend_name + " has " + std::to_string(n));
    *w.d = std::move(c.value()->v);
  }
  // SPEDAS: any of the three missing, all three zeros.
  if (!all_eclipse_vars) {
    r.initial_delta_phi.assign(n, 0.0);
    r.idpu_spinper.assign(n, 0.0);
    segflags.assign(n, 0.0);
  }
  for (const Want& w : wants) {
    if (!w.i) continue;
    w.i->resize(n);
    // IDL stores them in LONG fields: a conversion that truncates.
    for (size_t k = 0; k < n; ++k) (*w.i)[k] = static_cast<int64_t>(std::trunc((*w.d)[k]));
  }
  *out = std::move(r);
  return Status::ok();
}

// Appends b's records to a (both one model).
void append(SpinSegmentRecords& a, SpinSegmentRecords&& b) {
  auto cat = [](auto& x, auto& y) { x.insert(x.end(), y.begin(), y.end()); };
  cat(a.t1, b.t1), cat(a.t2, b.t2), cat(a.spinper, b.spinper), cat(a.c, b.c), cat(a.phaserr, b.phaserr);
  cat(a.maxgap, b.maxgap), cat(a.initial_delta_phi, b.initial_delta_phi), cat(a.idpu_spinper, b.idpu_spinper);
  cat(a.nspins, b.nspins), cat(a.npts, b.npts), cat(a.segflags, b.segflags);
}

// Records in start-time order, a start time within 1 us of the one kept before it dropped.
SpinSegmentRecords sorted_unique(const SpinSegmentRecords& r) {
  std::vector<size_t> order(r.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return r.t1[a] < r.t1[b]; });
  SpinSegmentRecords o;
  for (size_t k : order) {
    if (!o.t1.empty() && std::fabs(r.t1[k] - o.t1.back()) <= 1e-6) continue;
    o.t1.push_back(r.t1[k]), o.t2.push_back(r.t2[k]), o.spinper.push_back(r.spinper[k]), o.c.push_back(r.c[k]);
    o.phaserr.push_back(r.phaserr[k]), o.maxgap.push_back(r.maxgap[k]);
    o.initial_delta_phi.push_back(r.initial_delta_phi[k]), o.idpu_spinper.push_back(r.idpu_spinper[k]);
    o.nspins.push_back(r.nspins[k]), o.npts.push_back(r.npts[k]), o.segflags.push_back(r.segflags[k]);
  }
  return o;
}

// Pairs (time, value...) sorted by time, duplicates of a time dropped.
void sort_unique_by_time(std::vector<double>& t, std::vector<double>& v, std::vector<double>* w = nullptr) {
  std::vector<size_t> order(t.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return t[a] < t[b]; });
  std::vector<double> t2, v2, w2;
  for (size_t k : order) {
    if (!t2.empty() && t[k] == t2.back()) continue;
    t2.push_back(t[k]);
    v2.push_back(v[k]);
    if (w) w2.push_back((*w)[k]);
  }
  t = std::move(t2);
  v = std::move(v2);
  if (w) *w = std::move(w2);
}

// The probe letter of a state file: the first variable named th?_spin_tend.
std::optional<char> probe_of(const cdf::CdfFile& f) {
  for (const cdf::Variable& v : f.variables())
    if (v.name.size() == 13 && v.name.compare(0, 2, "th") == 0 && v.name.compare(3, 10, "_spin_tend") == 0)
      return v.name[2];
  return std::nullopt;
}

Status read_one(const std::string& path, char* probe, SpinModelInput* in) {
  auto f = cdf::CdfFile::open(path);
  if (!f.is_ok()) return f.status();
  const cdf::CdfFile& file = f.value();
  const auto found = probe_of(file);
  if (!found) return Status::not_found(path + ": th?_spin_tend: missing (not a state CDF with a spin model)");
  if (*probe == 0) *probe = *found;
  const std::string th = std::string("th") + *probe;
  if (*found != *probe && !file.find(th + "_spin_tend"))
    return Status::invalid_argument(path + ": a state file of probe " + std::string(1, *found) + ", not " + *probe);
  SpinSegmentRecords std_r, ecl_r;
  if (Status st = read_model(file, th + "_spin_", true, &std_r); !st.is_ok()) return st;
  if (Status st = read_model(file, th + "_spin_ecl_", false, &ecl_r); !st.is_ok()) return st;
  append(in->standard, std::move(std_r));
  append(in->eclipse, std::move(ecl_r));
  const std::string corr = th + "_spin_correction";
  auto ct = times_of(file, corr, corr + "_time");
  if (!ct.is_ok()) return ct.status();
  auto cv = column(file, corr);
  if (!cv.is_ok()) return cv.status();
  if (cv.value()) {
    if (!ct.value() || ct.value()->v.size() != cv.value()->v.size())
      return Status::parse_error(path + ": " + corr + ": its values and times disagree in records");
    in->correction.time.insert(in->correction.time.end(), ct.value()->v.begin(), ct.value()->v.end());
    in->correction.value.insert(in->correction.value.end(), cv.value()->v.begin(), cv.value()->v.end());
    in->correction.single_precision = in->correction.single_precision || cv.value()->single;
  }
  const std::string off = th + "_spin_ecl_fgm_corr_offset", tend = th + "_spin_ecl_fgm_corr_tend";
  auto ov = column(file, off);
  if (!ov.is_ok()) return ov.status();
  auto ot = column(file, tend);
  if (!ot.is_ok()) return ot.status();
  if (ov.value() && ot.value()) {
    auto os = times_of(file, tend, tend + "_time");
    if (!os.is_ok()) return os.status();
    const size_t n = ov.value()->v.size();
    if (!os.value() || os.value()->v.size() != n || ot.value()->v.size() != n)
      return Status::parse_error(path + ": " + off + ", " + tend + ": disagree in records");
    auto cat = [](std::vector<double>& a, const std::vector<double>& b) { a.insert(a.end(), b.begin(), b.end()); };
    cat(in->fgm_corr_start, os.value()->v);
    cat(in->fgm_corr_end, ot.value()->v);
    cat(in->fgm_corr_offset, ov.value()->v);
  }
  return Status::ok();
}

}  // namespace

Result<SpinModelInput> read_state_spin_model(const std::vector<std::string>& paths, char probe) {
  if (paths.empty()) return Status::invalid_argument("no state file");
  SpinModelInput in;
  for (const std::string& p : paths)
    if (Status st = read_one(p, &probe, &in); !st.is_ok()) return st;
  in.standard = sorted_unique(in.standard);
  in.eclipse = sorted_unique(in.eclipse);
  sort_unique_by_time(in.correction.time, in.correction.value);
  sort_unique_by_time(in.fgm_corr_start, in.fgm_corr_offset, &in.fgm_corr_end);
  return in;
}

Result<SpinModel> load_spin_model(const std::vector<std::string>& paths, const SpinModelOptions& opts, char probe) {
  auto in = read_state_spin_model(paths, probe);
  if (!in.is_ok()) return in.status();
  std::string source;
  for (const std::string& p : paths) source += (source.empty() ? "" : ",") + p;
  return SpinModel::build(in.value(), opts, source);
}

Result<SpinModels> load_spin_models(const std::vector<std::string>& paths, const SpinModelOptions& opts) {
  std::vector<std::string> files;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (!std::filesystem::is_directory(p, ec)) {
      files.push_back(p);
      continue;
    }
    std::vector<std::string> found;
    for (auto it = std::filesystem::recursive_directory_iterator(p, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec))
      if (it->is_regular_file(ec) && it->path().extension() == ".cdf") found.push_back(it->path().string());
    if (ec) return Status::io_error(p + ": cannot list: " + ec.message());
    std::sort(found.begin(), found.end());
    files.insert(files.end(), found.begin(), found.end());
  }
  if (files.empty()) return Status::not_found("no state file (th?_l1_state_YYYYMMDD.cdf) in " + paths.front());
  std::array<std::vector<std::string>, kNumProbes> by_probe;
  for (const std::string& f : files) {
    const std::string base = std::filesystem::path(f).filename().string();
    int probe = base.size() > 3 && base[3] == '_' ? probe_index(base.substr(0, 3)) : -1;
    if (probe < 0) {
      auto cdf = cdf::CdfFile::open(f);
      if (!cdf.is_ok()) return cdf.status();
      const auto letter = probe_of(cdf.value());
      if (!letter) return Status::not_found(f + ": th?_spin_tend: missing (not a state CDF with a spin model)");
      probe = probe_index(std::string("th") + *letter);
      if (probe < 0) return Status::parse_error(f + ": th" + *letter + "_spin_tend: not a probe fgmcal knows");
    }
    by_probe[static_cast<size_t>(probe)].push_back(f);
  }
  SpinModels out;
  for (size_t p = 0; p < kNumProbes; ++p) {
    if (by_probe[p].empty()) continue;
    auto m = load_spin_model(by_probe[p], opts, kProbeNames[p][2]);
    if (!m.is_ok()) return m.status();
    out[p] = std::make_shared<const SpinModel>(std::move(m.value()));
  }
  return out;
}

}  // namespace fgmcal
