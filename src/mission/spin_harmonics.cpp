#include "fgmcal/spin_harmonics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fgmcal/calibrator.h"
#include "fgmcal/interpol.h"
#include "fgmcal/line_fields.h"

namespace fgmcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

Result<SpinHarmonicTable> SpinHarmonicTable::parse(std::string_view text, const std::string& source) {
  SpinHarmonicTable t;
  t.source_ = source;
  Status st = details::for_each_line(text, [&](std::string_view line, size_t n) -> Status {
    double v[4] = {kNaN, kNaN, kNaN, kNaN};
    size_t k = 0;
    details::for_each_field(line, [&](std::string_view f) {
      // read_ascii: an unreadable field is NaN; tokens beyond the template's four are ignored.
      if (k < 4 && !details::parse_double(f, &v[k])) v[k] = kNaN;
      ++k;
    });
    if (k == 0) return Status::ok();  // a blank line
    if (!std::isfinite(v[0])) return Status::parse_error(source + ":" + std::to_string(n) + ": DEGREE is not a number");
    if (!t.rows_.empty() && !(v[0] > t.rows_.back().degree))
      return Status::parse_error(source + ":" + std::to_string(n) + ": DEGREE does not increase");
    t.rows_.push_back(Row{v[0], {v[1], v[2], v[3]}});
    return Status::ok();
  });
  if (!st.is_ok()) return st;
  if (t.rows_.size() < 2) return Status::parse_error(source + ": fewer than two rows (nothing to interpolate)");
  return t;
}

std::array<double, 3> SpinHarmonicTable::at(double phi) const {
  const size_t s = interpol_segment(rows_.size(), phi, [&](size_t k) { return rows_[k].degree; });
  const Row& a = rows_[s];
  const Row& b = rows_[s + 1];
  std::array<double, 3> v{};
  for (size_t c = 0; c < 3; ++c) v[c] = interpol_linear(phi, a.degree, b.degree, a.offset[c], b.offset[c]);
  return v;
}

Result<ShadowIntervals> ShadowIntervals::parse(std::string_view text, const std::string& source) {
  ShadowIntervals s;
  Status st = details::for_each_line(text, [&](std::string_view line, size_t n) -> Status {
    line = details::trim_blanks(line);
    if (line.empty() || line.front() == '#' || (n == 1 && line.rfind("start", 0) == 0)) return Status::ok();
    const size_t comma = line.find(',');
    double a = 0, b = 0;
    if (comma == std::string_view::npos || !details::parse_double(details::trim_blanks(line.substr(0, comma)), &a) ||
        !details::parse_double(details::trim_blanks(line.substr(comma + 1)), &b) || !std::isfinite(a) ||
        !std::isfinite(b) || !(b > a)) {
      return Status::parse_error(source + ":" + std::to_string(n) + ": expected start,stop (unix s, stop > start)");
    }
    s.spans_.emplace_back(a, b);
    return Status::ok();
  });
  if (!st.is_ok()) return st;
  // Sorted and merged where they overlap: a sample is in shadow iff the last span starting at or before it holds it.
  std::sort(s.spans_.begin(), s.spans_.end());
  std::vector<std::pair<double, double>> merged;
  for (const auto& sp : s.spans_) {
    if (!merged.empty() && sp.first <= merged.back().second)
      merged.back().second = std::max(merged.back().second, sp.second);
    else
      merged.push_back(sp);
  }
  s.spans_ = std::move(merged);
  return s;
}

bool ShadowIntervals::contains(double t) const {
  auto it = std::upper_bound(spans_.begin(), spans_.end(), t, [](double u, const auto& sp) { return u < sp.first; });
  return it != spans_.begin() && t < std::prev(it)->second;
}

HarmonicMatrix harmonic_matrix(const CalRecord& rec, const SampleParams& p, const CalOptions& opts) {
  Eigen::Matrix3d mf = Eigen::Matrix3d::Identity();
  if (filter_applies(opts, p))
    mf = filter_matrix(opts.filter_model, p.rate_hz, p.spin_period > 0 ? p.spin_period : rec.spin_period);
  const Eigen::Matrix3d a = mf * rec.matrix;
  HarmonicMatrix h;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) h.m[3 * r + c] = a(r, c);
  return h;
}

SpinHarmonicRemover::Outcome SpinHarmonicRemover::remove(double t, const PhaseReference& phase, const SampleParams& p,
                                                         double* bx, double* by, double* bz) {
  if (!phase.valid()) return Outcome::kNoPhase;
  if (shadows_ && shadows_->contains(t)) return Outcome::kShadow;
  auto table = tables_.table_for(probe_, t);
  if (!table.is_ok()) {
    if (table_error_.is_ok()) table_error_ = table.status();
    return Outcome::kNoTable;
  }
  const auto s = table.value()->at(phase.degrees(t));
  if (const size_t rec = cal_.select(t); rec != rec_ || !same_state(p, params_)) {
    rec_ = rec;
    params_ = p;
    m_ = harmonic_matrix(cal_[rec], p, opts_);
  }
  apply_spin_harmonics(m_, s, bx, by, bz);
  return Outcome::kCorrected;
}

uint32_t SpinHarmonicRemover::flag_of(Outcome o) {
  switch (o) {
    case Outcome::kCorrected:
      return kFlagSpinHarmonics;
    case Outcome::kNoPhase:
    case Outcome::kNoTable:
      return kFlagSpinHarmonicsSkipped;
    case Outcome::kShadow:
      break;
  }
  return 0;
}

}  // namespace fgmcal
