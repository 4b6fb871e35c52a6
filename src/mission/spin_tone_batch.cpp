// The mission's batch algorithm (remove_spin_tone_exact): chunk fits along
// each interval, running medians, the greedy choice of knots and the
// interpolation between them; the batches of thm_cal_fgm.pro.
#include <algorithm>
#include <cmath>
#include <vector>

#include "details/idl_stats.h"
#include "fgmcal/spin_tone.h"
#include "fgmcal/thread_pool.h"

namespace fgmcal {
namespace {

using details::idl_stddev;
using details::interpolate;
using details::mean_of;

// The chunk fits are independent and are most of the removal's cost: they
// are split over the process's threads (ThreadPool::shared(), at most 4 at
// once). Each chunk's result is written by one piece into its own slot, so the
// output does not depend on the number of threads. A piece that runs out of
// memory is fitted again by the caller.
template <typename Fn>
void fit_chunks_in_parallel(long n, const Fn& fit_range) {
  ThreadPool& pool = ThreadPool::shared();
  const long parts = static_cast<long>(pool.width());
  if (parts == 1 || n < 64) {
    fit_range(0, n);
    return;
  }
  const long per = (n + parts - 1) / parts;
  std::vector<char> done(static_cast<size_t>(parts), 0);
  pool.parallel_for(static_cast<size_t>(parts), [&](size_t w) {
    const long c0 = std::min(n, per * static_cast<long>(w)), c1 = std::min(n, c0 + per);
    try {
      if (c0 < c1) fit_range(c0, c1);
      done[w] = 1;
    } catch (...) {  // bad_alloc: fitted again below
    }
  });
  for (long w = 0; w < parts; ++w) {
    const long c0 = std::min(n, per * w), c1 = std::min(n, c0 + per);
    if (!done[static_cast<size_t>(w)] && c0 < c1) fit_range(c0, c1);
  }
}

// The chunk length of the batch: trunc(2.5 / sp), sp the first step of a
// batch of more than two samples (else the type's nominal period).
// Returns 0 when no usable chunk exists.
size_t chunk_samples(std::span<const double> time, const SpinToneConstants& k, double* sp) {
  *sp = k.sample_period;
  long spp = k.chunk;
  if (time.size() > 2) {
    *sp = time[1] - time[0];
    const double q = kSpinToneChunkSeconds / *sp;
    // Long() truncates; a value it cannot represent (a non-positive or
    // infinite period) yields no usable chunk length.
    spp = (q >= 1.0 && q < 2147483648.0) ? static_cast<long>(q) : 0;
  }
  return spp < 1 ? 0 : static_cast<size_t>(spp);
}

// Interval edges with IDL's circular SHIFT: a begin where time steps back or
// forward by more than an hour from the previous sample, an end before it.
struct Intervals {
  std::vector<size_t> ib, ie;
  size_t count() const { return std::min(ib.size(), ie.size()); }
};
Intervals find_intervals(std::span<const double> time) {
  const size_t n = time.size();
  Intervals r;
  for (size_t i = 0; i < n; ++i) {
    const double dprev = time[i] - time[(i + n - 1) % n];
    if (dprev > kSpinToneMaxGap || dprev < 0.0) r.ib.push_back(i);
    const double dnext = time[i] - time[(i + 1) % n];
    if (dnext < -kSpinToneMaxGap || dnext > 0.0) r.ie.push_back(i);
  }
  return r;
}

// The kept chunk fits of one interval starting at `first`: their offsets
// (P4) and mean times, compacted (chunks without a kept fit have time 0 and
// are dropped).
void fit_interval(std::span<const double> time, std::span<const double> data, size_t first, long n_potoff, size_t spp,
                  double sp, std::vector<double>* raw_off, std::vector<double>* raw_time) {
  raw_off->assign(static_cast<size_t>(n_potoff), 0.0);
  raw_time->assign(static_cast<size_t>(n_potoff), 0.0);
  const auto fit_range = [&](long c0, long c1) {
    for (long c = c0; c < c1; ++c) {
      const size_t at = first + static_cast<size_t>(c) * spp;
      const auto per_data = data.subspan(at, spp);
      const auto per_time = time.subspan(at, spp);
      const auto [tmin, tmax] = std::minmax_element(per_time.begin(), per_time.end());
      if (!(*tmax - *tmin < sp * (static_cast<double>(spp) - 0.5))) continue;
      bool finite = true;
      for (double t : per_time) finite = finite && std::isfinite(t);
      if (!finite) continue;
      const ChunkFit f = fit_chunk(per_data);
      if (!f.ok) continue;
      bool good = std::isfinite(f.fmin);
      for (double v : f.p) good = good && std::isfinite(v);
      if (good && std::sqrt(f.fmin) <= kSpinToneMaxResidual) {
        (*raw_off)[static_cast<size_t>(c)] = f.p[4];
        (*raw_time)[static_cast<size_t>(c)] = mean_of(per_time);
      }
    }
  };
  fit_chunks_in_parallel(n_potoff, fit_range);
  size_t n_raw = 0;
  for (size_t c = 0; c < raw_off->size(); ++c) {
    if ((*raw_time)[c] != 0.0 && std::isfinite((*raw_time)[c]) && std::isfinite((*raw_off)[c])) {
      (*raw_off)[n_raw] = (*raw_off)[c];
      (*raw_time)[n_raw] = (*raw_time)[c];
      ++n_raw;
    }
  }
  raw_off->resize(n_raw);
  raw_time->resize(n_raw);
}

struct Median {
  double off = 0, time = 0, quality = 0;
  int status = 0;
};

// The running medians over a block and their validity; returns the valid
// ones. `in_med_count` is the mission's `in_med`, whose element count
// outlives one interval: it is what the running median tests, and it is only
// re-assigned when the window spans more than a block (or by the
// valid-median list after an interval).
std::vector<Median> running_medians(const std::vector<double>& raw_off, const std::vector<double>& raw_time,
                                    const SpinToneConstants& k, long* in_med_count) {
  const size_t n_raw = raw_off.size();
  std::vector<Median> med(n_raw);
  size_t in_rf = 0;
  // The window [in_rf, i] only grows at its end and shrinks at its start:
  // its values are kept sorted (the median is then an index).
  std::vector<double> sorted(raw_off.begin(), raw_off.begin() + std::min<ptrdiff_t>(k.min_fits / 4 - 1, n_raw));
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = static_cast<size_t>(k.min_fits / 4 - 1); i < n_raw; ++i) {
    sorted.insert(std::upper_bound(sorted.begin(), sorted.end(), raw_off[i]), raw_off[i]);
    if (raw_time[i] - raw_time[in_rf] > k.block_s) {
      // where(raw_time[in_rf..i] > raw_time[i] - mbl): count and first index.
      long count = 0;
      size_t first = i;
      for (size_t j = in_rf; j <= i; ++j) {
        if (raw_time[j] > raw_time[i] - k.block_s) {
          if (count == 0) first = j;
          ++count;
        }
      }
      *in_med_count = count;
      for (size_t j = in_rf; j < first; ++j) sorted.erase(std::lower_bound(sorted.begin(), sorted.end(), raw_off[j]));
      in_rf = first;
    }
    if (*in_med_count >= k.min_fits / 4) {
      const std::span<const double> w(raw_off.data() + in_rf, i - in_rf + 1);
      const std::span<const double> wt(raw_time.data() + in_rf, i - in_rf + 1);
      med[i].off = sorted[sorted.size() / 2];  // IDL MEDIAN: the upper middle of an even count
      med[i].time = mean_of(wt);
      const double sd = idl_stddev(w);
      med[i].quality = sd / std::sqrt(static_cast<double>(*in_med_count));
      med[i].status = (sd <= k.max_stddev && *in_med_count >= k.min_fits) ? 1 : 0;
    }
  }
  // The valid medians (a one-element window has a NaN stddev and drops out here).
  std::vector<Median> valid;
  for (const Median& m : med) {
    if (m.time != 0.0 && std::isfinite(m.off) && std::isfinite(m.time) && std::isfinite(m.quality)) valid.push_back(m);
  }
  // IDL's WHERE returns -1 (one element) when nothing matches.
  *in_med_count = valid.empty() ? 1 : static_cast<long>(valid.size());
  return valid;
}

// The knots: the good medians by quality, greedily (the best, then the best
// of those more than 3.5 min from it, ...), in time order. (The mission also
// walks all medians, in_status0, but only for its validation output
// fulloffset; the offset never sees it.)
bool choose_knots(const std::vector<Median>& valid, std::vector<double>* kt, std::vector<double>* kv) {
  std::vector<size_t> s1;
  for (size_t j = 0; j < valid.size(); ++j)
    if (valid[j].status == 1) s1.push_back(j);
  if (s1.empty()) return false;
  std::stable_sort(s1.begin(), s1.end(), [&](size_t a, size_t b) { return valid[a].quality < valid[b].quality; });
  std::vector<std::pair<double, double>> knots;  // (time, offset)
  while (true) {
    const Median& best = valid[s1.front()];
    knots.emplace_back(best.time, best.off);
    std::vector<size_t> rest;
    for (size_t j : s1)
      if (std::fabs(valid[j].time - best.time) > kSpinToneMinKnotSpacing) rest.push_back(j);
    if (rest.empty()) break;
    s1 = std::move(rest);
  }
  std::stable_sort(knots.begin(), knots.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [t, v] : knots) {
    kt->push_back(t);
    kv->push_back(v);
  }
  return true;
}

// The offsets of interval [ib, ie] from its knots: held before the first knot
// and after the last, over the whole batch clamped into the interval
// (where(...) > in_ib, < in_ie), then the interpolation between.
void assign_offsets(std::span<const double> time, size_t ib, size_t ie, const std::vector<double>& kt,
                    const std::vector<double>& kv, std::span<double> offset, std::span<uint8_t> corrected) {
  const size_t n = time.size();
  const double tfirst = kt.front(), tlast = kt.back();
  const double vfirst = kv.front(), vlast = kv.back();
  size_t max_fi = ib, min_li = ie;
  bool any_fi = false, any_li = false;
  for (size_t i = 0; i < n; ++i) {
    if (time[i] <= tfirst) {
      const size_t j = std::max(i, ib);
      offset[j] = vfirst;
      corrected[j] = 1;
      max_fi = any_fi ? std::max(max_fi, j) : j;
      any_fi = true;
    }
  }
  if (!any_fi) {  // where() found nothing: index -1 clamped to in_ib
    offset[ib] = vfirst;
    corrected[ib] = 1;
    max_fi = ib;
  }
  for (size_t i = 0; i < n; ++i) {
    if (time[i] >= tlast) {
      const size_t j = std::min(i, ie);
      offset[j] = vlast;
      corrected[j] = 1;
      min_li = any_li ? std::min(min_li, j) : j;
      any_li = true;
    }
  }
  if (!any_li) {
    offset[ie] = vlast;
    corrected[ie] = 1;
    min_li = ie;
  }
  // The mission's subscript range max(in_fi)+1 : min(in_li)-1 must not be
  // empty or reversed (IDL stops with an error there); we interpolate
  // nothing in that case.
  if (kt.size() > 1 && max_fi + 1 <= min_li - 1 && min_li >= 1) {
    for (size_t i = max_fi + 1; i <= min_li - 1; ++i) {
      offset[i] = interpolate(kt, kv, time[i]);
      corrected[i] = 1;
    }
  }
}

}  // namespace

void spin_tone_batch_offsets(std::span<const double> time, std::span<const double> data, DataType type,
                             std::span<double> offset, std::span<uint8_t> corrected) {
  std::fill(offset.begin(), offset.end(), 0.0);
  std::fill(corrected.begin(), corrected.end(), uint8_t{0});
  const SpinToneConstants k = spin_tone_constants(type);
  double sp = 0.0;
  const size_t spp = chunk_samples(time, k, &sp);
  if (spp == 0) return;
  const Intervals iv = find_intervals(time);
  long in_med_count = 0;
  std::vector<double> raw_off, raw_time;
  for (size_t it = 0; it < iv.count(); ++it) {
    const long n_samples = static_cast<long>(iv.ie[it]) - static_cast<long>(iv.ib[it]) + 1;
    const long n_potoff = n_samples / static_cast<long>(spp);
    if (n_potoff < k.min_fits) continue;
    fit_interval(time, data, iv.ib[it], n_potoff, spp, sp, &raw_off, &raw_time);
    if (static_cast<long>(raw_off.size()) < k.min_fits) continue;
    const std::vector<Median> valid = running_medians(raw_off, raw_time, k, &in_med_count);
    if (valid.empty()) continue;
    std::vector<double> kt, kv;
    if (!choose_knots(valid, &kt, &kv)) continue;
    assign_offsets(time, iv.ib[it], iv.ie[it], kt, kv, offset, corrected);
  }
}

std::vector<IndexRange> spin_tone_batches(std::span<const double> time, const CalFile& cal) {
  const size_t n = time.size();
  if (n == 0) return {};
  const size_t istart = cal.select(time[0]);
  // The mission searches the last sample's record from istart onwards.
  const size_t istop = std::max(istart, cal.select(time[n - 1]));
  if (istart == istop) return {IndexRange{0, n - 1}};
  const size_t nb = istop - istart + 1;
  std::vector<double> edges(nb + 1);
  for (size_t j = 0; j < nb; ++j) edges[j] = cal[istart + j].time;
  edges[0] = time[0];
  edges[nb] = time[n - 1] + 1.0;
  std::vector<long> ss_start(nb, -1), ss_end(nb, -1);
  std::vector<double> dt(nb, 0.0);
  for (size_t j = 0; j < nb; ++j) {
    for (size_t i = 0; i < n; ++i) {
      if (time[i] >= edges[j] && time[i] < edges[j + 1]) {
        if (ss_start[j] < 0) ss_start[j] = static_cast<long>(i);
        ss_end[j] = static_cast<long>(i);
      }
    }
    if (ss_start[j] >= 0) dt[j] = time[static_cast<size_t>(ss_end[j])] - time[static_cast<size_t>(ss_start[j])];
  }
  // Durations are those before any merge, as in the mission.
  for (size_t j = 0; j < nb; ++j) {
    if (dt[j] < 600.0) {
      if (j + 1 < nb) {
        ss_end[j] = ss_end[j + 1];
        ss_start[j + 1] = -1;
        ss_end[j + 1] = -1;
      } else {
        ss_start[j] = ss_start[j - 1];
        ss_start[j - 1] = -1;
        ss_end[j - 1] = -1;
      }
    }
  }
  std::vector<IndexRange> out;
  for (size_t j = 0; j < nb; ++j) {
    if (ss_start[j] == -1) continue;
    // An end of -1 is IDL's last element (negative subscripts count from the end).
    const long e = ss_end[j] < 0 ? static_cast<long>(n) + ss_end[j] : ss_end[j];
    if (e < ss_start[j]) continue;
    out.push_back(IndexRange{static_cast<size_t>(ss_start[j]), static_cast<size_t>(e)});
  }
  if (out.empty()) return {IndexRange{0, n - 1}};
  return out;
}

void remove_spin_tone_exact(std::span<const double> time, std::span<double> x, std::span<double> y, DataType type,
                            const CalFile& cal, std::span<double> off_x, std::span<double> off_y,
                            std::span<uint8_t> corrected) {
  std::fill(off_x.begin(), off_x.end(), 0.0);
  std::fill(off_y.begin(), off_y.end(), 0.0);
  std::fill(corrected.begin(), corrected.end(), uint8_t{0});
  std::vector<double> off;
  std::vector<uint8_t> mask;
  for (const IndexRange& b : spin_tone_batches(time, cal)) {
    const size_t len = b.last - b.first + 1;
    off.resize(len);
    mask.resize(len);
    const auto t = time.subspan(b.first, len);
    for (int c = 0; c < 2; ++c) {
      std::span<double> v = (c == 0 ? x : y).subspan(b.first, len);
      std::span<double> o = (c == 0 ? off_x : off_y).subspan(b.first, len);
      spin_tone_batch_offsets(t, v, type, off, mask);
      for (size_t i = 0; i < len; ++i) {
        v[i] -= off[i];
        o[i] += off[i];
        corrected[b.first + i] |= mask[i];
      }
    }
  }
}

}  // namespace fgmcal
