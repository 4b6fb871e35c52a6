#include "fgmcal/calibrator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fgmcal/check.h"
#include "kernel.h"

namespace fgmcal {

namespace {

// The REQUIRES of apply() and apply_reference(), one place for both.
void check_apply_contract(const CalFile& cal, const SampleParams& p, const CountsView& in, const SslView& out) {
  FGMCAL_DCHECK(!cal.empty(), "apply() with an empty CalFile");
  FGMCAL_DCHECK(in.b2.size() == in.size() && in.b3.size() == in.size(), "CountsView axes of unequal sizes");
  FGMCAL_DCHECK(out.y.size() == out.size() && out.z.size() == out.size(), "SslView axes of unequal sizes");
  FGMCAL_DCHECK(out.size() >= in.size(), "output smaller than the input");
  FGMCAL_DCHECK(p.rate_hz > 0.0 && std::isfinite(p.rate_hz), "sample rate not > 0 and finite");
}

}  // namespace
namespace {

// First index in [lo, n) whose time is >= limit (n if none). Times are
// non-decreasing within a batch, so a binary search is exact.
size_t first_at_or_after(const TimeAxis& t, size_t lo, size_t n, double limit) {
  size_t hi = n;
  while (lo < hi) {
    const size_t mid = lo + (hi - lo) / 2;
    if (t.at(mid) >= limit)
      hi = mid;
    else
      lo = mid + 1;
  }
  return lo;
}

// Probe E's Bz from kProbeEBzUnusableFrom: NaN (the mission does not publish it as measured).
size_t blank_unusable_bz(const CalFile& cal, const CalOptions& opts, const TimeAxis& t, size_t n, const SslView& out) {
  if (!opts.probe_e_bz_unusable || cal.probe() != kProbeE) return 0;
  const size_t from = first_at_or_after(t, 0, n, kProbeEBzUnusableFrom);
  for (size_t i = from; i < n; ++i) out.z[i] = std::numeric_limits<double>::quiet_NaN();
  return n - from;
}

bool non_standard(const CalOptions& opts, const SampleParams& p) {
  return p.mode != 0 && !(opts.fge_ignores_mode && p.type == DataType::kFge);
}

// Calls fn(record, off, end) for each run [off, end) of samples of one record,
// in order; the first is `first`.
template <typename Fn>
void for_each_record_run(const CalFile& cal, const TimeAxis& t, size_t n, size_t first, Fn&& fn) {
  size_t off = 0;
  while (off < n) {
    const size_t rec = off == 0 ? first : cal.select(t.at(off));
    // Searching from off + 1 guarantees progress even for unsorted times.
    const size_t end = first_at_or_after(t, off + 1, n, cal.next_change(rec));
    fn(rec, off, end);
    off = end;
  }
}

void note_records(std::span<uint32_t> records, size_t rec, size_t off, size_t end) {
  if (!records.empty()) std::fill(records.begin() + off, records.begin() + end, static_cast<uint32_t>(rec));
}

void add_bz_drift(const CalFile& cal, size_t rec, const TimeAxis& t, size_t off, size_t n, const SslView& out) {
  for (size_t i = off; i < off + n; ++i) out.z[i] += cal.bz_correction(rec, t.at(i));
}

}  // namespace

Calibrator::Calibrator(CalOptions opts) : opts_(opts) {}

const Affine3& Calibrator::lookup(const CalFile& cal, uint64_t version, size_t record, const SampleParams& p) {
  // The spin period only matters when the filter applies; normalising it
  // keeps one entry per record for unfiltered data with varying spin input.
  const bool filt = filter_applies(opts_, p);
  const double spin = filt ? (p.spin_period > 0.0 ? p.spin_period : cal[record].spin_period) : 0.0;
  const uint8_t filter = filt ? 1 : 0;
  for (Entry& e : cache_) {
    if (e.valid && e.version == version && e.record == record && e.rate == p.rate_hz && e.spin == spin &&
        e.range[0] == p.range[0] && e.range[1] == p.range[1] && e.range[2] == p.range[2] && e.type == p.type &&
        e.filter == filter) {
      ++hits_;
      return e.affine;
    }
  }
  ++misses_;
  Entry& e = cache_[next_slot_];
  next_slot_ = (next_slot_ + 1) % kCacheSize;
  e.valid = true;
  e.version = version;
  e.record = record;
  e.rate = p.rate_hz;
  e.spin = spin;
  for (int i = 0; i < 3; ++i) e.range[i] = p.range[i];
  e.type = p.type;
  e.filter = filter;
  e.affine = fold(cal[record], p, opts_);
  return e.affine;
}

ApplyReport Calibrator::apply(const CalFile& cal, uint64_t version, const SampleParams& p, const TimeAxis& t,
                              const CountsView& in, const SslView& out, std::span<uint32_t> records) {
  check_apply_contract(cal, p, in, out);
  FGMCAL_DCHECK(records.empty() || records.size() >= in.size(), "records smaller than the input");
  ApplyReport rep;
  const size_t n = in.size();
  if (n == 0) return rep;
  rep.first_record = cal.select(t.at(0));
  if (t.at(0) < cal[0].time) rep.flags |= kFlagBeforeFirstRecord;
  if (non_standard(opts_, p)) {
    fill_nan(out, n);
    rep.nan_samples = n;
    rep.records_used = 1;
    rep.flags |= kFlagNonStandardMode;
    if (!records.empty())
      for_each_record_run(cal, t, n, rep.first_record,
                          [&](size_t rec, size_t off, size_t end) { note_records(records, rec, off, end); });
    return rep;
  }
  if (filter_applies(opts_, p)) rep.flags |= kFlagFilterCorrected;
  for_each_record_run(cal, t, n, rep.first_record, [&](size_t rec, size_t off, size_t end) {
    const size_t len = end - off;
    apply_affine(lookup(cal, version, rec, p), in.subview(off, len), out.subview(off, len));
    if (cal[rec].has_bz_drift) {
      add_bz_drift(cal, rec, t, off, len, out);
      rep.flags |= kFlagBzDrift;
    }
    note_records(records, rec, off, end);
    ++rep.records_used;
  });
  if (rep.records_used > 1) rep.flags |= kFlagRecordChange;
  rep.bz_unavailable = blank_unusable_bz(cal, opts_, t, n, out);
  if (rep.bz_unavailable) rep.flags |= kFlagBzUnavailable;
  return rep;
}

ApplyReport Calibrator::apply_reference(const CalFile& cal, const CalOptions& opts, const SampleParams& p,
                                        const TimeAxis& t, const CountsView& in, const SslView& out) {
  check_apply_contract(cal, p, in, out);
  ApplyReport rep;
  const size_t n = in.size();
  if (n == 0) return rep;
  rep.first_record = cal.select(t.at(0));
  size_t last = static_cast<size_t>(-1);
  for (size_t i = 0; i < n; ++i) {
    const size_t rec = cal.select(t.at(i));
    if (rec != last) ++rep.records_used;
    last = rec;
    const SslView one = out.subview(i, 1);
    if (non_standard(opts, p)) {
      fill_nan(one, 1);
      ++rep.nan_samples;
      continue;
    }
    const Affine3 f = fold(cal[rec], p, opts);
    apply_affine_scalar(f, in.subview(i, 1), one);
    one.z[0] += cal.bz_correction(rec, t.at(i));
    if (opts.probe_e_bz_unusable && cal.probe() == kProbeE && t.at(i) >= kProbeEBzUnusableFrom) {
      one.z[0] = std::numeric_limits<double>::quiet_NaN();
      ++rep.bz_unavailable;
    }
  }
  return rep;
}

}  // namespace fgmcal
