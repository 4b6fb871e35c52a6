// The causal spin-tone estimate of the daemon (SpinToneLive).
#include <algorithm>
#include <cmath>
#include <vector>

#include "fgmcal/calibrator.h"
#include "fgmcal/spin_tone.h"

namespace fgmcal {

void SpinToneLive::Window::add(int64_t chunk, double v) {
  if (count == 0) {
    shift = v;
    sum = sumsq = sp = spp = spv = 0.0;
  }
  if (count == ring.size()) expire(ring[head].chunk + 1, 0);  // cannot happen within a block
  ring[(head + count) % ring.size()] = Fit{chunk, v};
  ++count;
  sorted.insert(std::upper_bound(sorted.begin(), sorted.end(), v), v);
  const double u = static_cast<double>(chunk) + half, d = v - shift;
  sum += d;
  sumsq += d * d;
  sp += u;
  spp += u * u;
  spv += u * d;
}

void SpinToneLive::Window::expire(int64_t now, int64_t block_chunks) {
  while (count > 0 && ring[head].chunk <= now - block_chunks) {
    const Fit old = ring[head];
    sorted.erase(std::lower_bound(sorted.begin(), sorted.end(), old.value));
    const double u = static_cast<double>(old.chunk) + half, d = old.value - shift;
    sum -= d;
    sumsq -= d * d;
    sp -= u;
    spp -= u * u;
    spv -= u * d;
    head = (head + 1) % ring.size();
    --count;
  }
}

void SpinToneLive::Window::update(int64_t now, int64_t block_chunks, const SpinToneConstants& k) {
  if (static_cast<long>(count) >= k.min_fits) {
    const double n = static_cast<double>(count);
    const double var = std::max(0.0, (sumsq - sum * sum / n) / (n - 1.0));
    if (std::sqrt(var) <= k.max_stddev) {
      est = sorted[count / 2];  // the upper middle, as IDL's MEDIAN
      centre = sp / n;
      const double den = n * spp - sp * sp;
      slope = (kTrend && den > 0.0) ? (n * spv - sp * sum) / den : 0.0;
      est_chunk = now;
      have_est = true;
      return;
    }
  }
  // No good median now: the last good one holds for up to a block.
  if (have_est && est_chunk <= now - block_chunks) have_est = false;
}

SpinToneLive::SpinToneLive() : cx_(kMaxChunk), cy_(kMaxChunk), cosk_(kMaxChunk), sink_(kMaxChunk) {
  for (Window& w : win_) {
    w.ring.resize(kMaxWindow);
    w.sorted.reserve(kMaxWindow);
  }
}

void SpinToneLive::reset() {
  filled_ = 0;
  have_last_ = false;
  have_interval_ = false;
  chunk_broken_ = false;
  interval_samples_ = 0;
  for (Window& w : win_) {
    w.head = w.count = 0;
    w.sorted.clear();
    w.have_est = false;
  }
}

bool SpinToneLive::prepare_basis(double omega) {
  if (omega == basis_omega_ && spp_ == basis_spp_) return basis_ok_;
  basis_omega_ = omega;
  basis_spp_ = spp_;
  double a[5][5] = {};
  for (size_t k = 0; k < spp_; ++k) {
    const double kk = static_cast<double>(k);
    cosk_[k] = std::cos(omega * kk);
    sink_[k] = std::sin(omega * kk);
    const double f[5] = {cosk_[k], sink_[k], kk * cosk_[k], kk * sink_[k], 1.0};
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j <= i; ++j) a[i][j] += f[i] * f[j];
  }
  // Cholesky of the normal matrix; a degenerate basis (omega near 0 or pi) fits nothing.
  basis_ok_ = true;
  for (int j = 0; j < 5; ++j) {
    double d = a[j][j];
    for (int m = 0; m < j; ++m) d -= chol_[j][m] * chol_[j][m];
    if (!(d > 1e-9 * static_cast<double>(spp_))) {
      basis_ok_ = false;
      return false;
    }
    chol_[j][j] = std::sqrt(d);
    for (int i = j + 1; i < 5; ++i) {
      double s = a[i][j];
      for (int m = 0; m < j; ++m) s -= chol_[i][m] * chol_[j][m];
      chol_[i][j] = s / chol_[j][j];
    }
  }
  return true;
}

bool SpinToneLive::fit_live(const std::vector<double>& v, double* offset) const {
  double b[5] = {}, yy = 0.0;
  for (size_t k = 0; k < spp_; ++k) {
    const double kk = static_cast<double>(k);
    const double c = cosk_[k] * v[k], s = sink_[k] * v[k];
    b[0] += c;
    b[1] += s;
    b[2] += kk * c;
    b[3] += kk * s;
    b[4] += v[k];
    yy += v[k] * v[k];
  }
  // Solve L z = b, L^T beta = z; the residual is y.y - beta.b.
  double z[5], beta[5];
  for (int i = 0; i < 5; ++i) {
    double s = b[i];
    for (int m = 0; m < i; ++m) s -= chol_[i][m] * z[m];
    z[i] = s / chol_[i][i];
  }
  for (int i = 4; i >= 0; --i) {
    double s = z[i];
    for (int m = i + 1; m < 5; ++m) s -= chol_[m][i] * beta[m];
    beta[i] = s / chol_[i][i];
  }
  double fit = 0.0;
  for (int i = 0; i < 5; ++i) fit += beta[i] * b[i];
  const double res = std::max(0.0, (yy - fit) / static_cast<double>(spp_));
  if (!std::isfinite(res) || !std::isfinite(beta[4]) || std::sqrt(res) > kSpinToneMaxResidual) return false;
  *offset = beta[4];
  return true;
}

void SpinToneLive::end_chunk() {
  const SpinToneConstants k = spin_tone_constants(type_);
  const double chunk_s = static_cast<double>(spp_) / rate_;
  const auto idx = static_cast<int64_t>(std::llround((chunk_t0_ - interval_t0_) / chunk_s));
  const auto block_chunks = static_cast<int64_t>(std::floor(k.block_s / chunk_s + 1e-9));
  const bool contiguous = last_t_ - chunk_t0_ < (static_cast<double>(spp_) - 0.5) / rate_;
  if (!chunk_broken_ && contiguous && prepare_basis(chunk_omega_)) {
    double off = 0.0;
    if (fit_live(cx_, &off)) win_[0].add(idx, off);
    if (fit_live(cy_, &off)) win_[1].add(idx, off);
  }
  for (Window& w : win_) {
    w.expire(idx, block_chunks);
    w.update(idx, block_chunks, k);
  }
  filled_ = 0;
  chunk_broken_ = false;
}

size_t SpinToneLive::process(DataType type, double start_time, double rate_hz, double spin_period, double record_time,
                             double next_change, std::span<double> x, std::span<double> y, std::span<double> off_x,
                             std::span<double> off_y) {
  const double omega = spin_period > 0 ? 2.0 * std::numbers::pi / (spin_period * rate_hz) : 0.0;
  const auto spp = static_cast<size_t>(std::clamp(kSpinToneChunkSeconds * rate_hz, 0.0, double(kMaxChunk)));
  const size_t n = x.size();
  // The calibrator's time axis (the wire contract's sample clock).
  const TimeAxis axis{start_time, rate_hz, {}};
  const auto time_of = [&](size_t i) { return axis.at(i); };
  size_t corrected = 0;
  // Segments of samples that share a chunk and a record: the checks once per
  // segment, the per-sample work in plain loops.
  for (size_t i = 0; i < n;) {
    const double t = time_of(i);
    // A new interval: medians never span a gap of over an hour, a time going
    // backwards, a change of rate (chunk length) or of cal record.
    const double rec = t >= next_change ? next_change : record_time;
    if (!have_last_ || t - last_t_ > kSpinToneMaxGap || t < last_t_ || rate_hz != rate_ || type != type_ ||
        spp != spp_ || rec != record_time_)
      reset();
    record_time_ = rec;
    type_ = type;
    rate_ = rate_hz;
    spp_ = spp;
    have_last_ = true;
    if (spp_ < 2) {
      std::fill(off_x.begin() + static_cast<ptrdiff_t>(i), off_x.end(), 0.0);
      std::fill(off_y.begin() + static_cast<ptrdiff_t>(i), off_y.end(), 0.0);
      last_t_ = time_of(n - 1);
      break;
    }
    if (!have_interval_) {
      interval_t0_ = t;
      have_interval_ = true;
    }
    size_t len = std::min(n - i, spp_ - filled_);
    if (t < next_change) {  // the record changes inside the frame: the segment ends there
      for (size_t j = i + 1; j < i + len; ++j) {
        if (time_of(j) >= next_change) {
          len = j - i;
          break;
        }
      }
    }
    if (filled_ == 0) {
      chunk_t0_ = t;
      chunk_omega_ = omega;
      for (Window& w : win_) w.half = (static_cast<double>(spp_) - 1.0) / (2.0 * static_cast<double>(spp_));
    }
    bool finite = true;
    for (size_t j = 0; j < len; ++j) {
      cx_[filled_ + j] = x[i + j];
      cy_[filled_ + j] = y[i + j];
      finite &= std::isfinite(x[i + j]) & std::isfinite(y[i + j]);
    }
    if (!finite) chunk_broken_ = true;
    // The sample numbers in the interval from the segment's time: rounding of
    // t (which depends on the frame cut) cannot change them.
    const auto n0 = static_cast<double>(std::llround((t - interval_t0_) * rate_hz));
    const double inv_spp = 1.0 / static_cast<double>(spp_);
    for (size_t c = 0; c < 2; ++c) {
      const Window& w = win_[c];
      std::span<double> v = c == 0 ? x : y;
      std::span<double> o = c == 0 ? off_x : off_y;
      if (!w.have_est) {
        std::fill(o.begin() + static_cast<ptrdiff_t>(i), o.begin() + static_cast<ptrdiff_t>(i + len), 0.0);
        continue;
      }
      for (size_t j = 0; j < len; ++j) {
        const double u = (n0 + static_cast<double>(j)) * inv_spp;
        const double off = w.est + w.slope * (u - w.centre);
        v[i + j] -= off;
        o[i + j] = off;
      }
    }
    if (win_[0].have_est || win_[1].have_est) corrected += len;
    filled_ += len;
    last_t_ = time_of(i + len - 1);
    i += len;
    if (filled_ == spp_) end_chunk();
  }
  return corrected;
}

}  // namespace fgmcal
