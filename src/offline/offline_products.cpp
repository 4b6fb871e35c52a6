#include "fgmcal/offline_products.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include "fgmcal/attitude_file.h"
#include "fgmcal/cal_file.h"
#include "fgmcal/probe.h"
#include "fgmcal/spin_fit_csv.h"

namespace fgmcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void set3(double* d, const Vec3& v) {
  for (int k = 0; k < 3; ++k) d[k] = v[k];
}

std::string write_failed(const std::string& path) {
  return path + ": write failed: " + std::strerror(errno);
}

}  // namespace

Status parse_coordinates(const std::string& list, ProductOptions* out) {
  size_t pos = 0;
  while (pos <= list.size()) {
    const size_t comma = std::min(list.find(',', pos), list.size());
    const std::string name = list.substr(pos, comma - pos);
    if (name == "dsl")
      out->dsl = true;
    else if (name == "gse")
      out->gse = true;
    else if (name == "gsm")
      out->gsm = true;
    else if (name != "ssl")
      return Status::invalid_argument("--coordinates: '" + name + "' is not one of ssl,dsl,gse,gsm");
    pos = comma + 1;
  }
  return Status::ok();
}

CalibratedCsvColumns OfflineProducts::columns(CalibratedCsvColumns base) const {
  base.dsl = o_.dsl;
  base.gse = o_.gse;
  base.gsm = o_.gsm;
  return base;
}

Result<OfflineProducts::Series*> OfflineProducts::series(const std::string& name) {
  for (auto& s : series_)
    if (s->name == name) return s.get();
  auto s = std::make_unique<Series>();
  s->name = name;
  if (o_.shared_fits) {
    if (!series_.empty()) return Status::invalid_argument("spin fits of a second series '" + name + "' for one file");
    s->shared = o_.shared_fits;
    series_.push_back(std::move(s));
    return series_.back().get();
  }
  const std::string& fits = o_.spin_fits_path;
  const bool cdf = fits.size() > 4 &&
                   (fits.compare(fits.size() - 4, 4, ".cdf") == 0 || fits.compare(fits.size() - 4, 4, ".CDF") == 0);
  if (series_.empty()) {
    s->path = o_.spin_fits_path;
  } else {
    const std::string& p = o_.spin_fits_path;
    const std::string ext = cdf ? ".cdf" : ".csv";
    const std::string stem = p.size() > 4 && p.compare(p.size() - 4, 4, ext) == 0 ? p.substr(0, p.size() - 4) : p;
    s->path = stem + "_" + name + ext;
  }
  if (cdf) {
    // A recording's series is "thX_fgh": its own probe.
    const std::string probe = probe_index(name.substr(0, 3)) >= 0 ? name.substr(0, 3) : o_.probe;
    if (probe_index(probe) < 0)
      return Status::invalid_argument(s->path + ": a CDF needs the probe for its names (--probe)");
    auto w = SpinFitCdfWriter::create(s->path, probe, o_.gse, o_.gsm, o_.source, o_.generated_by);
    if (!w.is_ok()) return w.status();
    s->cdf = std::move(w.value());
    series_.push_back(std::move(s));
    return series_.back().get();
  }
  auto out = PartFile::open(s->path);
  if (!out.is_ok()) return out.status();
  s->out = std::move(out.value());
  if (std::fputs(spin_fit_csv_header(o_.gse, o_.gsm).c_str(), s->out.file()) < 0)
    return Status::io_error(write_failed(s->out.part()));
  series_.push_back(std::move(s));
  return series_.back().get();
}

Status OfflineProducts::write_fit(Series& s, const SpinFit& f) {
  char line[kMaxSpinFitRowChars];
  SpinFitRow r{f.time, f.bx, f.by, f.bz, f.a, f.sigma, f.npoints};
  GeoVectors g{};
  if (o_.gse || o_.gsm) {
    g = dsl_to_geo(*o_.attitude, f.time, Vec3{f.bx, f.by, f.bz});
    if (o_.gse) r.gse = g.gse.data();
    if (o_.gsm) r.gsm = g.gsm.data();
  }
  ++st_.spins;
  if (f.npoints > kSpinFitMinPoints) ++st_.fitted;
  if (s.shared) return s.shared->row(r);
  if (s.cdf) return s.cdf->row(r);
  const size_t len = static_cast<size_t>(write_spin_fit_row(line, r) - line);
  if (std::fwrite(line, 1, len, s.out.file()) != len) return Status::io_error(write_failed(s.out.part()));
  return Status::ok();
}

Status OfflineProducts::on_row(const std::string& name, CalibratedRow& row, const PhaseReference& phase) {
  if (!phase.valid()) ++st_.no_phase;
  if (o_.dsl || o_.gse || o_.gsm) {
    Vec3 dsl{kNaN, kNaN, kNaN};
    GeoVectors g{{kNaN, kNaN, kNaN}, {kNaN, kNaN, kNaN}};
    if (phase.valid()) {
      dsl = ssl_to_dsl(phase.radians(row.t), row.x, row.y, row.z);
      if (o_.gse || o_.gsm) {
        if (!o_.attitude->covers(row.t)) ++st_.beyond_attitude;
        g = geo_.at(*o_.attitude, row.t, dsl);
      }
    }
    set3(row.dsl, dsl);
    set3(row.gse, g.gse);
    set3(row.gsm, g.gsm);
  }
  if (sink_)
    if (Status st = sink_(name, row); !st.is_ok()) return st;
  if (!o_.spin_fits()) return Status::ok();
  auto s = series(name);
  if (!s.is_ok()) return s.status();
  Series& ser = *s.value();
  Status st = Status::ok();
  ser.fitter.push(row.t, row.x, row.z, phase, [&](const SpinFit& f) {
    if (st.is_ok()) st = write_fit(ser, f);
  });
  return st;
}

Status OfflineProducts::finish() {
  for (auto& s : series_) {
    if (s->shared) continue;  // its file's owner closes it
    if (s->cdf) {
      if (Status st = s->cdf->close(); !st.is_ok()) return st;
      st_.files.push_back(s->path);
      continue;
    }
    if (Status st = s->out.commit(); !st.is_ok()) return st;
    st_.files.push_back(s->path);
  }
  series_.clear();
  return Status::ok();
}

void OfflineProducts::abandon() {
  for (auto& s : series_) {
    s->out.abandon();
    s->cdf.reset();  // removes its partial file
  }
  series_.clear();
}

Result<ProductOptions> product_options(const std::string& coordinates, const std::string& attitude,
                                       const std::string& spin_fits) {
  ProductOptions p;
  if (Status st = parse_coordinates(coordinates, &p); !st.is_ok()) return st;
  p.spin_fits_path = spin_fits;
  if ((p.gse || p.gsm) && attitude.empty())
    return Status::invalid_argument("--coordinates gse or gsm needs --attitude FILE (time,spinras,spindec)");
  if (!attitude.empty()) {
    auto att = load_attitude_file(attitude);
    if (!att.is_ok()) return att.status();
    p.attitude = std::make_shared<Attitude>(std::move(att.value()));
  }
  return p;
}

}  // namespace fgmcal
