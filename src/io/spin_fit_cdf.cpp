#include "fgmcal/spin_fit_cdf.h"

#include <cmath>
#include <iterator>
#include <tuple>

#include "details/istp_attributes.h"
#include "fgmcal/tt2000.h"

namespace fgmcal {

using cdf::CdfWriter;
using cdf::Type;

namespace {
constexpr size_t kChunk = 4096;  // fits per append
}  // namespace

Result<std::unique_ptr<SpinFitCdfWriter>> SpinFitCdfWriter::create(const std::string& path, const std::string& probe,
                                                                   bool gse, bool gsm, const std::string& source,
                                                                   const std::string& generated_by) {
  auto w = CdfWriter::create(path, {});
  if (!w.is_ok()) return w.status();
  std::unique_ptr<SpinFitCdfWriter> s(new SpinFitCdfWriter());
  s->owned_ = std::move(w.value());
  s->w_ = s->owned_.get();
  s->probe_ = probe;
  s->path_ = path;
  details::global_attributes(*s->w_, probe, source, generated_by, path);
  if (Status st = s->declare(probe, gse, gsm); !st.is_ok()) return st;
  return s;
}

Result<std::unique_ptr<SpinFitCdfWriter>> SpinFitCdfWriter::attach(CdfWriter& file, const std::string& probe, bool gse,
                                                                   bool gsm) {
  std::unique_ptr<SpinFitCdfWriter> s(new SpinFitCdfWriter());
  s->w_ = &file;
  if (Status st = s->declare(probe, gse, gsm); !st.is_ok()) return st;
  return s;
}

Status SpinFitCdfWriter::declare(const std::string& probe, bool gse, bool gsm) {
  SpinFitCdfWriter* s = this;
  CdfWriter& c = *w_;
  const std::string b = probe + "_fgs";
  Status st = Status::ok();
  std::tie(s->time_, s->epoch_) = details::time_variables(c, b, "Spin fit", &st);
  if (!st.is_ok()) return st;
  const auto vector = [&](const std::string& sys) {
    const int v = c.add_variable(b + "_" + sys, Type::kDouble, {3});
    details::vector_attributes(c, v, b, "Spin-fit magnetic field B", sys);
    return v;
  };
  s->dsl_ = vector("dsl");
  if (gse) s->gse_ = vector("gse");
  if (gsm) s->gsm_ = vector("gsm");
  const auto scalar = [&](const std::string& name, Type type, const std::string& var_type, const std::string& what,
                          const char* units) {
    const int v = c.add_variable(b + "_" + name, type, {});
    c.variable_attribute("VAR_TYPE", v, CdfWriter::text(var_type));
    c.variable_attribute("CATDESC", v, CdfWriter::text(what));
    c.variable_attribute("FIELDNAM", v, CdfWriter::text(name));
    c.variable_attribute("DISPLAY_TYPE", v, CdfWriter::text("time_series"));
    c.variable_attribute("DEPEND_0", v, CdfWriter::text(b + "_epoch"));
    c.variable_attribute("DEPEND_TIME", v, CdfWriter::text(b + "_time"));
    if (units) c.variable_attribute("UNITS", v, CdfWriter::text(units));
    c.variable_attribute("FILLVAL", v,
                         type == Type::kInt4 ? CdfWriter::int32s({-2147483647 - 1}) : CdfWriter::doubles({-1.0e31}));
    return v;
  };
  s->btotal_ = scalar("btotal", Type::kDouble, "data", "Spin-fit magnetic field magnitude |B| (DSL)", "nT");
  c.variable_attribute("LABLAXIS", s->btotal_, CdfWriter::text("|B|"));
  s->a_ = scalar("a", Type::kDouble, "support_data", "Spin fit: the constant term A of SSL x", "nT");
  s->sigma_ = scalar("sigma", Type::kDouble, "support_data", "Spin fit: the residual's standard deviation", "nT");
  s->npoints_ = scalar("npoints", Type::kInt4, "support_data", "Spin fit: the points kept after clipping", nullptr);
  c.variable_attribute("VALIDMIN", s->npoints_, CdfWriter::int32s({0}));
  c.variable_attribute("VALIDMAX", s->npoints_, CdfWriter::int32s({2147483647}));
  for (int v : {s->a_, s->sigma_}) {
    c.variable_attribute("VALIDMIN", v, CdfWriter::doubles({-1.0e5}));
    c.variable_attribute("VALIDMAX", v, CdfWriter::doubles({1.0e5}));
  }
  return Status::ok();
}

Status SpinFitCdfWriter::row(const SpinFitRow& r) {
  if (std::isnan(first_time_)) first_time_ = r.time;
  t_.push_back(r.time);
  v_epoch_.push_back(cdf::tt2000_from_unix(r.time));
  v_dsl_.insert(v_dsl_.end(), {r.bx, r.by, r.bz});
  if (gse_ >= 0) v_gse_.insert(v_gse_.end(), r.gse, r.gse + 3);
  if (gsm_ >= 0) v_gsm_.insert(v_gsm_.end(), r.gsm, r.gsm + 3);
  v_btotal_.push_back(std::sqrt(r.bx * r.bx + r.by * r.by + r.bz * r.bz));
  v_a_.push_back(r.a);
  v_sigma_.push_back(r.sigma);
  v_npoints_.push_back(static_cast<int32_t>(r.npoints));
  return t_.size() >= kChunk ? flush() : Status::ok();
}

Status SpinFitCdfWriter::flush() {
  const size_t n = t_.size();
  if (n == 0) return Status::ok();
  const std::pair<int, const void*> parts[] = {
      {time_, t_.data()},    {epoch_, v_epoch_.data()}, {dsl_, v_dsl_.data()},
      {gse_, v_gse_.data()}, {gsm_, v_gsm_.data()},     {btotal_, v_btotal_.data()},
      {a_, v_a_.data()},     {sigma_, v_sigma_.data()}, {npoints_, v_npoints_.data()}};
  for (const auto& [var, data] : parts)
    if (var >= 0)
      if (Status st = w_->append(var, data, n); !st.is_ok()) return st;
  for (auto* v : {&t_, &v_dsl_, &v_gse_, &v_gsm_, &v_btotal_, &v_a_, &v_sigma_}) v->clear();
  v_epoch_.clear();
  v_npoints_.clear();
  return Status::ok();
}

Status SpinFitCdfWriter::close() {
  if (Status st = flush(); !st.is_ok()) return st;
  if (!owned_) return Status::ok();  // the file's owner names it
  owned_->global_attribute("Logical_file_id", {CdfWriter::text(details::logical_file_id(probe_, first_time_, path_))});
  return owned_->close();
}

}  // namespace fgmcal
