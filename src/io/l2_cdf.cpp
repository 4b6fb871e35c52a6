// The ISTP attributes as THEMIS uses them (CDF.md s.3; cdf_load_vars.pro
// L83-109): every variable has VAR_TYPE, CATDESC, FIELDNAM; data vectors
// DEPEND_0 (the epoch), DEPEND_TIME (the unix-seconds time the mission's
// loaders prefer), LABL_PTR_1, UNITS, FILLVAL, VALIDMIN/MAX, FORMAT,
// DISPLAY_TYPE and COORDINATE_SYSTEM.
#include "fgmcal/l2_cdf.h"

#include <cmath>
#include <tuple>
#include <vector>

#include "details/istp_attributes.h"
#include "fgmcal/tt2000.h"

namespace fgmcal {

std::string l2_day_path(const std::string& root, const std::string& probe, const std::string& yyyymmdd) {
  return root + "/" + probe + "/l2/fgm/" + yyyymmdd.substr(0, 4) + "/" + probe + "_l2_fgm_" + yyyymmdd + "_v01.cdf";
}

using cdf::CdfWriter;
using cdf::Type;

namespace {

constexpr size_t kChunk = 8192;  // rows per append

}  // namespace

struct L2CdfWriter::Series {
  std::string base;
  int time = -1, epoch = -1, ssl = -1, dsl = -1, gse = -1, gsm = -1, btotal = -1, flags = -1, cal_time = -1, tone = -1;
  std::vector<double> t, v_ssl, v_dsl, v_gse, v_gsm, v_btotal, v_cal, v_tone;
  std::vector<int64_t> v_epoch;
  std::vector<int32_t> v_flags;
};

Result<std::unique_ptr<L2CdfWriter>> L2CdfWriter::create(const std::string& path, L2CdfOptions options) {
  auto w = CdfWriter::create(path, {options.gzip_level});
  if (!w.is_ok()) return w.status();
  std::unique_ptr<L2CdfWriter> l(new L2CdfWriter());
  l->w_ = std::move(w.value());
  l->o_ = std::move(options);
  l->path_ = path;
  details::global_attributes(*l->w_, l->o_.probe, l->o_.source, l->o_.generated_by, path);
  if (!l->o_.parents.empty()) {
    std::vector<cdf::AttrValue> parents;
    for (const std::string& f : l->o_.parents) parents.push_back(CdfWriter::text(f));
    l->w_->global_attribute("Parents", std::move(parents));
  }
  return l;
}

L2CdfWriter::~L2CdfWriter() = default;

Status L2CdfWriter::declare(DataType type) {
  auto s = std::make_unique<Series>();
  const std::string b = o_.probe + "_" + data_type_name(type);
  const std::string dt = details::upper(data_type_name(type));
  s->base = b;
  CdfWriter& w = *w_;
  const auto common = [&](int v, const std::string& var_type, const std::string& catdesc, const std::string& field) {
    w.variable_attribute("VAR_TYPE", v, CdfWriter::text(var_type));
    w.variable_attribute("CATDESC", v, CdfWriter::text(catdesc));
    w.variable_attribute("FIELDNAM", v, CdfWriter::text(field));
  };
  const auto time_series = [&](int v, bool depend) {
    w.variable_attribute("DISPLAY_TYPE", v, CdfWriter::text("time_series"));
    if (depend) {
      w.variable_attribute("DEPEND_0", v, CdfWriter::text(b + "_epoch"));
      w.variable_attribute("DEPEND_TIME", v, CdfWriter::text(b + "_time"));
    }
  };
  Status st = Status::ok();
  std::tie(s->time, s->epoch) = details::time_variables(w, b, dt + " sample", &st);
  if (!st.is_ok()) return st;
  const auto vector = [&](const std::string& sys) {
    const int v = w.add_variable(b + "_" + sys, Type::kDouble, {3});
    details::vector_attributes(w, v, b, dt + " magnetic field B", sys);
    return v;
  };
  s->ssl = vector("ssl");
  if (o_.columns.dsl) s->dsl = vector("dsl");
  if (o_.columns.gse) s->gse = vector("gse");
  if (o_.columns.gsm) s->gsm = vector("gsm");
  s->btotal = w.add_variable(b + "_btotal", Type::kDouble, {});
  common(s->btotal, "data", dt + " magnetic field magnitude |B|", "|B|");
  time_series(s->btotal, true);
  w.variable_attribute("LABLAXIS", s->btotal, CdfWriter::text("|B|"));
  w.variable_attribute("UNITS", s->btotal, CdfWriter::text("nT"));
  w.variable_attribute("FILLVAL", s->btotal, CdfWriter::doubles({-1.0e31}));
  w.variable_attribute("VALIDMIN", s->btotal, CdfWriter::doubles({0.0}));
  w.variable_attribute("VALIDMAX", s->btotal, CdfWriter::doubles({1.0e5}));
  w.variable_attribute("FORMAT", s->btotal, CdfWriter::text("E13.6"));
  s->flags = w.add_variable(b + "_flags", Type::kInt4, {});
  common(s->flags, "support_data", dt + " fgmcal flags (README: flag bits)", "Flags");
  time_series(s->flags, true);
  w.variable_attribute("FILLVAL", s->flags, CdfWriter::int32s({-2147483647 - 1}));
  w.variable_attribute("VALIDMIN", s->flags, CdfWriter::int32s({0}));
  w.variable_attribute("VALIDMAX", s->flags, CdfWriter::int32s({2147483647}));
  w.variable_attribute("FORMAT", s->flags, CdfWriter::text("I6"));
  s->cal_time = w.add_variable(b + "_cal_time", Type::kDouble, {});
  common(s->cal_time, "support_data", dt + " time of the cal record applied, unix seconds UTC", "Cal record time");
  time_series(s->cal_time, true);
  w.variable_attribute("UNITS", s->cal_time, CdfWriter::text("sec"));
  w.variable_attribute("FILLVAL", s->cal_time, CdfWriter::doubles({-1.0e31}));
  // Cal records of the mission begin in 2007; before 1970 or after 2100 is not a record time.
  w.variable_attribute("VALIDMIN", s->cal_time, CdfWriter::doubles({0.0}));
  w.variable_attribute("VALIDMAX", s->cal_time, CdfWriter::doubles({4102444800.0}));
  if (o_.columns.spin_tone) {
    s->tone = w.add_variable(b + "_spin_tone", Type::kDouble, {2});
    common(s->tone, "support_data", dt + " spin-tone offsets subtracted from SSL x, y", "Spin tone");
    time_series(s->tone, true);
    w.variable_attribute("UNITS", s->tone, CdfWriter::text("nT"));
    w.variable_attribute("FILLVAL", s->tone, CdfWriter::doubles({-1.0e31}));
  }
  series_[static_cast<size_t>(type)] = std::move(s);
  return Status::ok();
}

Status L2CdfWriter::row(DataType type, const CalibratedRow& r) {
  const auto k = static_cast<size_t>(type);
  if (!series_[k])
    if (Status st = declare(type); !st.is_ok()) return st;
  Series& s = *series_[k];
  if (std::isnan(first_time_)) first_time_ = r.t;
  s.t.push_back(r.t);
  s.v_epoch.push_back(cdf::tt2000_from_unix(r.t));
  s.v_ssl.insert(s.v_ssl.end(), {r.x, r.y, r.z});
  if (s.dsl >= 0) s.v_dsl.insert(s.v_dsl.end(), std::begin(r.dsl), std::end(r.dsl));
  if (s.gse >= 0) s.v_gse.insert(s.v_gse.end(), std::begin(r.gse), std::end(r.gse));
  if (s.gsm >= 0) s.v_gsm.insert(s.v_gsm.end(), std::begin(r.gsm), std::end(r.gsm));
  s.v_btotal.push_back(std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z));
  s.v_flags.push_back(static_cast<int32_t>(r.flags));
  s.v_cal.push_back(r.cal_time);
  if (s.tone >= 0) s.v_tone.insert(s.v_tone.end(), {r.tone_x, r.tone_y});
  return s.t.size() >= kChunk ? flush(s) : Status::ok();
}

Status L2CdfWriter::flush(Series& s) {
  const size_t n = s.t.size();
  if (n == 0) return Status::ok();
  const std::pair<int, const void*> parts[] = {{s.time, s.t.data()},          {s.epoch, s.v_epoch.data()},
                                               {s.ssl, s.v_ssl.data()},       {s.dsl, s.v_dsl.data()},
                                               {s.gse, s.v_gse.data()},       {s.gsm, s.v_gsm.data()},
                                               {s.btotal, s.v_btotal.data()}, {s.flags, s.v_flags.data()},
                                               {s.cal_time, s.v_cal.data()},  {s.tone, s.v_tone.data()}};
  for (const auto& [var, data] : parts)
    if (var >= 0)
      if (Status st = w_->append(var, data, n); !st.is_ok()) return st;
  for (auto* v : {&s.t, &s.v_ssl, &s.v_dsl, &s.v_gse, &s.v_gsm, &s.v_btotal, &s.v_cal, &s.v_tone}) v->clear();
  s.v_epoch.clear();
  s.v_flags.clear();
  return Status::ok();
}

Status L2CdfWriter::close() {
  for (auto& s : series_)
    if (s)
      if (Status st = flush(*s); !st.is_ok()) return st;
  w_->global_attribute("Logical_file_id", {CdfWriter::text(details::logical_file_id(o_.probe, first_time_, path_))});
  return w_->close();
}

}  // namespace fgmcal
