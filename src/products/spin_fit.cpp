#include "fgmcal/spin_fit.h"

#include <array>
#include <cmath>
#include <numbers>

#include "fgmcal/cal_math.h"
#include "fgmcal/coordinates.h"

namespace fgmcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// IDL MEAN and STDDEV (n - 1 denominator) over the kept samples.
void mean_stddev(const double* x, const std::vector<size_t>& keep, size_t n, double* m, double* s) {
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i) sum += x[keep[i]];
  *m = sum / static_cast<double>(n);
  double ss = 0.0;
  for (size_t i = 0; i < n; ++i) ss += (x[keep[i]] - *m) * (x[keep[i]] - *m);
  *s = std::sqrt(ss / (static_cast<double>(n) - 1.0));
}

// One clipping pass: keeps, in place, the samples within m -+ s k. Returns the count kept.
size_t clip(const double* x, std::vector<size_t>& keep, size_t n, double m, double s, double k) {
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i) {
    const double v = x[keep[i]];
    // spinfit.pro: x le m + s*k and x ge m - s*k (a NaN s keeps nothing).
    if (v <= m + s * k && v >= m - s * k) keep[kept++] = keep[i];
  }
  return kept;
}

// k_j = alpha + beta j, evaluated in single precision as the mission's float literals are.
double clip_factor(int j) {
  return static_cast<double>(kSpinFitAlpha + kSpinFitBeta * static_cast<float>(j));
}

// The 3x3 normal equations of x = A + B cos wt + C sin wt, solved by
// Gaussian elimination with partial pivoting.
bool solve3(std::array<std::array<double, 4>, 3> m, std::array<double, 3>* out) {
  for (size_t c = 0; c < 3; ++c) {
    size_t piv = c;
    for (size_t r = c + 1; r < 3; ++r)
      if (std::fabs(m[r][c]) > std::fabs(m[piv][c])) piv = r;
    if (m[piv][c] == 0.0) return false;
    std::swap(m[c], m[piv]);
    for (size_t r = c + 1; r < 3; ++r) {
      const double f = m[r][c] / m[c][c];
      for (size_t k = c; k < 4; ++k) m[r][k] -= f * m[c][k];
    }
  }
  for (size_t c = 3; c-- > 0;) {
    double v = m[c][3];
    for (size_t k = c + 1; k < 3; ++k) v -= m[c][k] * (*out)[k];
    (*out)[c] = v / m[c][c];
  }
  return true;
}

// The sin and cos of every sample's phase w (t - p), kept or not, in a loop
// without a branch that vectorises (spin_sincos_fast: within 1.1e-16 of
// libm's, coordinates.h); t non-decreasing, so if the ends are within its
// range every phase is (else spin_sincos: libm beyond).
void phases(const double* __restrict t, size_t n, double p, double w, double* __restrict c, double* __restrict s) {
  const auto in = [&](size_t i) { return std::fabs(w * (t[i] - p)) < kFastSinCosLimit; };
  if (in(0) && in(n - 1)) {
    for (size_t i = 0; i < n; ++i) {
      const SinCos sc = spin_sincos_fast(w * (t[i] - p));
      c[i] = sc.cos;
      s[i] = sc.sin;
    }
    return;
  }
  for (size_t i = 0; i < n; ++i) {
    const SinCos sc = spin_sincos(w * (t[i] - p));
    c[i] = sc.cos;
    s[i] = sc.sin;
  }
}

}  // namespace

SpinFit fit_spin(const double* t, const double* x, const double* z, size_t n, double p, double period, double tag) {
  SpinFitScratch scratch(n);
  return fit_spin(t, x, z, n, p, period, tag, scratch);
}

SpinFit fit_spin(const double* t, const double* x, const double* z, size_t n, double p, double period, double tag,
                 SpinFitScratch& scratch) {
  std::vector<size_t>& keep = scratch.keep;
  SpinFit f;
  f.time = tag;
  f.spin_start = p;
  f.spin_period = period;
  f.bx = f.by = f.bz = f.a = f.sigma = kNaN;
  if (n < kSpinFitMinPoints) return f;
  // The indices kept; pass 0 over all samples (a NaN in x makes m and s NaN: nothing is kept).
  keep.resize(n);  // REQUIRES: capacity >= n (SpinFitter reserves it)
  for (size_t i = 0; i < n; ++i) keep[i] = i;
  double m = 0.0, s = 0.0;
  mean_stddev(x, keep, n, &m, &s);
  size_t kept = clip(x, keep, n, m, s, clip_factor(0));
  if (kept == 0) return f;
  // Passes 1, 2, ...: until a pass removes nothing or at most min_points remain.
  size_t before = 0;
  for (int j = 1;; ++j) {
    before = kept;
    mean_stddev(x, keep, before, &m, &s);
    kept = clip(x, keep, before, m, s, clip_factor(j));
    if (kept == 0) return f;  // "all points are bad for this spin": npoints 0
    if (kept == before || kept <= kSpinFitMinPoints) break;
  }
  f.npoints = static_cast<uint32_t>(kept);
  f.sigma = s;
  double zs = 0.0;
  for (size_t i = 0; i < kept; ++i) zs += z[keep[i]];
  f.bz = zs / static_cast<double>(kept);
  if (kept <= kSpinFitMinPoints) return f;
  const double w = 2.0 * std::numbers::pi / period;
  scratch.cos.resize(n);  // REQUIRES: capacity >= n, as keep's
  scratch.sin.resize(n);
  phases(t, n, p, w, scratch.cos.data(), scratch.sin.data());
  double sc = 0, ss = 0, scs = 0, scc = 0, sss = 0, sx = 0, scx = 0, ssx = 0;
  for (size_t i = 0; i < kept; ++i) {
    const size_t k = keep[i];
    const double c = scratch.cos[k], sn = scratch.sin[k];
    sc += c;
    ss += sn;
    scs += sn * c;
    scc += c * c;
    sss += sn * sn;
    sx += x[k];
    scx += c * x[k];
    ssx += sn * x[k];
  }
  const double nn = static_cast<double>(kept);
  std::array<double, 3> abc{};
  if (!solve3({{{nn, sc, ss, sx}, {sc, scc, scs, scx}, {ss, scs, sss, ssx}}}, &abc)) return f;
  f.a = abc[0];
  f.bx = abc[1];
  f.by = abc[2];
  return f;
}

SpinFitter::SpinFitter(size_t max_samples_per_spin)
    : t_(max_samples_per_spin), x_(max_samples_per_spin), z_(max_samples_per_spin), scratch_(max_samples_per_spin) {}

void SpinFitter::reset() {
  n_ = 0;
  overflow_ = collecting_ = report_ = have_end_ = false;
}

SpinFitter::Step SpinFitter::classify(double t, const PhaseReference& phase, double* p) {
  // A spin period outside the instrument's (0.5..60 s) is no phase reference:
  // a tiny one would make every sample a spin, and a gap of them endless.
  if (!phase.valid() || !valid_spin_period(phase.period) || !std::isfinite(t)) {
    ++no_phase_;
    return Step::kDrop;
  }
  const double q = phase.spin_start(t);
  *p = q;
  if (collecting_) {
    if (std::fabs(q - p_) < period_ / 2.0) {
      if (n_ > 0 && t < t_[std::min(n_, t_.size()) - 1]) {
        ++backwards_;
        return Step::kDrop;
      }
      return Step::kAdd;
    }
    if (q > p_) return Step::kNewSpin;
    ++backwards_;
    return Step::kDrop;
  }
  if (have_end_ && q < end_ - period_ / 2.0) {
    ++backwards_;
    return Step::kDrop;
  }
  return Step::kNewSpin;
}

void SpinFitter::begin(double p, double period) {
  collecting_ = true;
  p_ = p;
  period_ = period;
  n_ = 0;
  overflow_ = false;
}

void SpinFitter::add(double t, double x, double z) {
  if (n_ == t_.size()) {
    if (!overflow_) ++overflows_;
    overflow_ = true;
    return;
  }
  t_[n_] = t;
  x_[n_] = x;
  z_[n_] = z;
  ++n_;
}

SpinFit SpinFitter::finish(double next_pulse) {
  const double tag = (p_ + next_pulse) / 2.0;
  if (overflow_) return fit_spin(nullptr, nullptr, nullptr, 0, p_, period_, tag);
  return fit_spin(t_.data(), x_.data(), z_.data(), n_, p_, period_, tag, scratch_);
}

}  // namespace fgmcal
