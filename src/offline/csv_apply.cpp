#include "fgmcal/csv_apply.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <thread>
#include <vector>

#include "fgmcal/calibrated_csv.h"

namespace fgmcal {
namespace {

constexpr size_t kBatch = 4096;

bool same_state(const SampleParams& a, const SampleParams& b) {
  return a.type == b.type && a.rate_hz == b.rate_hz && a.range[0] == b.range[0] && a.range[1] == b.range[1] &&
         a.range[2] == b.range[2] && a.mode == b.mode && a.filter == b.filter && a.spin_period == b.spin_period;
}

}  // namespace

void DacPlan::Track::append(int32_t v) {
  if (!runs.empty() && runs.back().value == v)
    ++runs.back().count;
  else
    runs.push_back(Run{1, v});
}

int32_t DacPlan::next(DataType type, size_t c) {
  Track& t = tracks_[static_cast<size_t>(type)][c];
  while (t.at < t.runs.size() && t.used >= t.runs[t.at].count) {
    ++t.at;
    t.used = 0;
  }
  if (t.at >= t.runs.size()) return 0;  // cannot happen: pass 2 reads what pass 1 read
  ++t.used;
  return t.runs[t.at].value;
}

Result<DacPlan> DacPlan::build(CsvSampleReader& in, const DacTable& table, size_t probe) {
  DacPlan plan;
  std::array<std::array<DacSeries, 3>, 3> series{};
  for (size_t t = 0; t < 3; ++t)
    for (size_t c = 0; c < 3; ++c) series[t][c].configure(static_cast<DataType>(t), table.at(probe, c));
  std::vector<CsvSample> rows;
  rows.reserve(kBatch);
  while (true) {
    rows.clear();
    auto got = in.read(rows, kBatch);
    if (!got.is_ok()) return got.status();
    if (got.value() == 0) break;
    for (const CsvSample& r : rows) {
      if (r.missing) continue;  // not a sample of the series (calibrate_csv skips it too)
      const size_t t = static_cast<size_t>(r.params.type);
      for (size_t c = 0; c < 3; ++c) {
        DacSeries& s = series[t][c];
        const bool had = s.samples() > 0;
        const int32_t fin = s.push(r.b[c], r.params.rate_hz);
        if (had) plan.tracks_[t][c].append(fin);
      }
    }
  }
  for (size_t t = 0; t < 3; ++t)
    for (size_t c = 0; c < 3; ++c) {
      if (series[t][c].samples() > 0) plan.tracks_[t][c].append(0);  // the series' last sample
      plan.jumps_ += series[t][c].jumps();
    }
  return plan;
}

void SpinTonePlan::collect(DataType type, double t, double x, double y, double z, uint32_t flags, double cal_time) {
  Series& s = series_[static_cast<size_t>(type)];
  s.t.push_back(t);
  s.x.push_back(x);
  s.y.push_back(y);
  s.z.push_back(z);
  s.flags.push_back(flags);
  s.cal_time.push_back(cal_time);
  order_.push_back(static_cast<uint8_t>(type));
}

void SpinTonePlan::solve(const CalFile& cal) {
  for (size_t k = 0; k < series_.size(); ++k) {
    Series& s = series_[k];
    s.ox.assign(s.t.size(), 0.0);
    s.oy.assign(s.t.size(), 0.0);
    s.mask.assign(s.t.size(), 0);
    remove_spin_tone_exact(s.t, s.x, s.y, static_cast<DataType>(k), cal, s.ox, s.oy, s.mask);
  }
  solved_ = true;
}

Status SpinTonePlan::write(std::FILE* out, CsvApplyStats* stats) {
  if (std::fputs(calibrated_csv_header({.frame = false, .spin_tone = true}).data(), out) < 0)
    return Status::io_error(std::string("output: write failed: ") + std::strerror(errno));
  for (const Series& s : series_)
    for (uint8_t m : s.mask) stats->spin_tone_corrected += m;
  // Formatting the numbers is most of the cost here: slices of rows are
  // formatted on the machine's cores (at most 4) into their own buffers and
  // written in order.
  const size_t workers = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
  constexpr size_t kSlice = 32768;
  std::vector<std::vector<char>> text(workers, std::vector<char>(kSlice * kMaxCalibratedRowChars));
  std::vector<size_t> bytes(workers);
  std::array<size_t, 3> at{};  // next row of each series
  const auto format = [&](size_t w, size_t r0, size_t r1, std::array<size_t, 3> pos) {
    char* p = text[w].data();
    for (size_t r = r0; r < r1; ++r) {
      const Series& s = series_[order_[r]];
      const size_t i = pos[order_[r]]++;
      CalibratedRow row;
      row.t = s.t[i];
      row.x = s.x[i];
      row.y = s.y[i];
      row.z = s.z[i];
      row.flags = s.flags[i] | (s.mask[i] ? kFlagSpinTone : 0u);
      row.cal_time = s.cal_time[i];
      row.tone_x = s.ox[i];
      row.tone_y = s.oy[i];
      p = write_calibrated_row(p, row, {.frame = false, .spin_tone = true});
    }
    bytes[w] = static_cast<size_t>(p - text[w].data());
  };
  for (size_t r0 = 0; r0 < order_.size(); r0 += workers * kSlice) {
    std::vector<std::thread> pool;
    std::vector<bool> threaded(workers, false);
    std::array<size_t, 3> pos = at;
    std::vector<std::array<size_t, 3>> starts(workers);
    std::vector<std::pair<size_t, size_t>> range(workers);
    for (size_t w = 0; w < workers; ++w) {
      const size_t a0 = std::min(order_.size(), r0 + w * kSlice), a1 = std::min(order_.size(), a0 + kSlice);
      starts[w] = pos;
      range[w] = {a0, a1};
      for (size_t r = a0; r < a1; ++r) ++pos[order_[r]];
    }
    at = pos;
    for (size_t w = 1; w < workers; ++w) {
      try {
        pool.emplace_back([&, w] { format(w, range[w].first, range[w].second, starts[w]); });
        threaded[w] = true;
      } catch (...) {  // no thread: formatted below
      }
    }
    format(0, range[0].first, range[0].second, starts[0]);
    for (std::thread& t : pool) t.join();
    for (size_t w = 1; w < workers; ++w)
      if (!threaded[w]) format(w, range[w].first, range[w].second, starts[w]);
    for (size_t w = 0; w < workers; ++w) {
      if (std::fwrite(text[w].data(), 1, bytes[w], out) != bytes[w])
        return Status::io_error(std::string("output: write failed: ") + std::strerror(errno));
    }
  }
  return Status::ok();
}

Status calibrate_csv(const CalFile& cal, const CalOptions& opts, CsvSampleReader& in, std::FILE* out,
                     CsvApplyStats* stats, const ProgressFn& progress, DacPlan* dac, SpinTonePlan* spin) {
  const bool collecting = spin && !spin->solved() && opts.spin_tone == SpinToneMode::kExact;
  const bool live = opts.spin_tone == SpinToneMode::kLive;
  const bool tone_columns = live;
  std::vector<std::unique_ptr<SpinToneLive>> lives;
  if (live)
    for (int k = 0; k < 3; ++k) lives.push_back(std::make_unique<SpinToneLive>());
  std::vector<double> stx(kBatch), sty(kBatch);
  Calibrator calib(opts);
  std::vector<CsvSample> rows;
  rows.reserve(kBatch);
  std::vector<int32_t> b1(kBatch), b2(kBatch), b3(kBatch);
  std::vector<double> t(kBatch), x(kBatch), y(kBatch), z(kBatch), cal_time(kBatch);
  std::vector<uint32_t> flags(kBatch), dac_flag(kBatch);
  std::vector<char> text(kBatch * kMaxCalibratedRowChars);
  CsvApplyStats st;
  std::array<double, 3> last_time{};
  std::array<bool, 3> have_last{};
  if (!collecting && std::fputs(calibrated_csv_header({.frame = false, .spin_tone = tone_columns}).data(), out) < 0)
    return Status::io_error(std::string("output: write failed: ") + std::strerror(errno));
  while (true) {
    rows.clear();
    auto got = in.read(rows, kBatch);
    if (!got.is_ok()) {
      if (stats) *stats = st;
      return got.status();
    }
    const size_t n = got.value();
    if (n == 0) break;
    for (size_t i = 0; i < n; ++i) {
      const auto series = static_cast<size_t>(rows[i].params.type);
      if (have_last[series] && rows[i].time < last_time[series]) ++st.time_backwards;
      have_last[series] = true;
      last_time[series] = rows[i].time;
      b1[i] = rows[i].b[0];
      b2[i] = rows[i].b[1];
      b3[i] = rows[i].b[2];
      t[i] = rows[i].time;
      dac_flag[i] = 0;
      if (dac && !rows[i].missing) {
        const DataType type = rows[i].params.type;
        const int32_t s1 = dac->next(type, 0), s2 = dac->next(type, 1), s3 = dac->next(type, 2);
        if (s1 | s2 | s3) {
          b1[i] = add_correction(b1[i], s1);
          b2[i] = add_correction(b2[i], s2);
          b3[i] = add_correction(b3[i], s3);
          dac_flag[i] = kFlagDacCorrected;
          ++st.dac_corrected;
        }
      }
    }
    size_t off = 0;
    while (off < n) {
      size_t end = off + 1;
      while (end < n && same_state(rows[end].params, rows[off].params) && rows[end].time >= rows[end - 1].time) ++end;
      const size_t len = end - off;
      const SampleParams& p = rows[off].params;
      TimeAxis axis;
      axis.times = std::span<const double>(t.data() + off, len);
      CountsView cv{std::span<const int32_t>(b1.data() + off, len), std::span<const int32_t>(b2.data() + off, len),
                    std::span<const int32_t>(b3.data() + off, len)};
      SslView sv{std::span<double>(x.data() + off, len), std::span<double>(y.data() + off, len),
                 std::span<double>(z.data() + off, len)};
      const ApplyReport rep = calib.apply(cal, 1, p, axis, cv, sv);
      for (size_t i = off; i < end; ++i) {
        flags[i] = (rep.flags & (kFlagNonStandardMode | kFlagFilterCorrected)) | dac_flag[i];
        const size_t rec = cal.select(t[i]);
        cal_time[i] = cal[rec].time;
        // Per row, not per run: a run that spans a record change may mix records with and without drift.
        if ((rep.flags & kFlagBzDrift) && cal[rec].has_bz_drift) flags[i] |= kFlagBzDrift;
        if (t[i] < cal[0].time) flags[i] |= kFlagBeforeFirstRecord;
        if ((rep.flags & kFlagBzUnavailable) && t[i] >= kProbeEBzUnusableFrom) flags[i] |= kFlagBzUnavailable;
        if (rows[i].missing) {
          x[i] = y[i] = z[i] = std::numeric_limits<double>::quiet_NaN();
          flags[i] = kFlagMissingCount;
          ++st.missing_counts;
        }
      }
      st.nan_samples += rep.nan_samples;
      st.bz_unavailable += rep.bz_unavailable;
      if (rep.flags & kFlagFilterCorrected) st.filter_corrected += len;
      off = end;
    }
    if (collecting) {
      for (size_t i = 0; i < n; ++i) spin->collect(rows[i].params.type, t[i], x[i], y[i], z[i], flags[i], cal_time[i]);
      st.samples += n;
      if (progress) progress(st, in.bytes_read());
      continue;
    }
    if (live) {
      for (size_t i = 0; i < n; ++i) {
        const SampleParams& p = rows[i].params;
        const size_t rec = cal.select(t[i]);
        const double spin_period = p.spin_period > 0 ? p.spin_period : cal[rec].spin_period;
        if (lives[static_cast<size_t>(p.type)]->process(
                p.type, t[i], p.rate_hz, spin_period, cal[rec].time, cal.next_change(rec),
                std::span<double>(x.data() + i, 1), std::span<double>(y.data() + i, 1),
                std::span<double>(stx.data() + i, 1), std::span<double>(sty.data() + i, 1))) {
          flags[i] |= kFlagSpinToneEstimated;
          ++st.spin_tone_corrected;
        }
      }
    }
    char* p = text.data();
    for (size_t i = 0; i < n; ++i) {
      CalibratedRow row;
      row.t = t[i];
      row.x = x[i];
      row.y = y[i];
      row.z = z[i];
      row.flags = flags[i];
      row.cal_time = cal_time[i];
      if (tone_columns) {
        row.tone_x = stx[i];
        row.tone_y = sty[i];
      }
      p = write_calibrated_row(p, row, {.frame = false, .spin_tone = tone_columns});
    }
    const size_t bytes = static_cast<size_t>(p - text.data());
    if (std::fwrite(text.data(), 1, bytes, out) != bytes)
      return Status::io_error(std::string("output: write failed: ") + std::strerror(errno));
    st.samples += n;
    if (progress) progress(st, in.bytes_read());
  }
  if (dac) st.dac_jumps = dac->jumps();
  if (stats) *stats = st;
  return Status::ok();
}

}  // namespace fgmcal
