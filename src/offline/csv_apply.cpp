#include "fgmcal/csv_apply.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <thread>
#include <vector>

#include "collected_series.h"
#include "fgmcal/async_writer.h"
#include "fgmcal/calibrated_csv.h"
#include "fgmcal/offline_products.h"
#include "fgmcal/spin_model.h"
#include "fgmcal/thread_pool.h"

namespace fgmcal {
namespace {

// Rows per batch: large enough that the two threads' halves take
// milliseconds (a cross-core wake-up is ~20 us), small enough for the cache.
constexpr size_t kBatch = 16384;

}  // namespace

namespace {

// One batch of input rows through the steps of calibrate_csv.
struct CsvBatch {
  std::span<const CsvSample> rows;
  const DacCorrection* dac = nullptr;  // rows' DAC corrections (null: off)
  std::vector<int32_t> b1, b2, b3;
  std::vector<double> t, x, y, z, cal_time, spin_period, stx, sty;
  std::vector<PhaseReference> phase;  // each row's, built once in calibrate_runs
  std::vector<uint32_t> flags, dac_flag, record;
  std::vector<char> text[2];  // alternate batches: one is written while the next is formatted
  int current = 0;
  std::vector<CalibratedRow> out_rows;  // with products: the rows as they saw them
  CsvBatch()
      : b1(kBatch),
        b2(kBatch),
        b3(kBatch),
        t(kBatch),
        x(kBatch),
        y(kBatch),
        z(kBatch),
        cal_time(kBatch),
        spin_period(kBatch),
        stx(kBatch),
        sty(kBatch),
        phase(kBatch),
        flags(kBatch),
        dac_flag(kBatch),
        record(kBatch),
        text{std::vector<char>(kBatch * kMaxCalibratedRowChars), std::vector<char>(kBatch * kMaxCalibratedRowChars)},
        out_rows(kBatch) {}
};

// Per-type time order is noted, counts are copied out and their DAC corrections (DacStream) added.
void take_counts(CsvBatch& b, size_t n, std::array<double, 3>& last_time, std::array<bool, 3>& have_last,
                 CsvApplyStats& st) {
  for (size_t i = 0; i < n; ++i) {
    const CsvSample& r = b.rows[i];
    const auto series = static_cast<size_t>(r.params.type);
    if (have_last[series] && r.time < last_time[series]) ++st.time_backwards;
    have_last[series] = true;
    last_time[series] = r.time;
    b.b1[i] = r.b[0];
    b.b2[i] = r.b[1];
    b.b3[i] = r.b[2];
    b.t[i] = r.time;
    b.dac_flag[i] = 0;
    if (b.dac && !r.missing) {
      const int32_t s1 = b.dac[i][0], s2 = b.dac[i][1], s3 = b.dac[i][2];
      if (s1 | s2 | s3) {
        b.b1[i] = add_correction(b.b1[i], s1);
        b.b2[i] = add_correction(b.b2[i], s2);
        b.b3[i] = add_correction(b.b3[i], s3);
        b.dac_flag[i] = kFlagDacCorrected;
        ++st.dac_corrected;
      }
    }
  }
}

// The spin model's phase reference of every row, and its spin period as the
// row's (Mfilter's, as thm_cal_fgm.pro L709 takes the model's per sample).
void take_model_phases(const SpinModel& model, CsvSample* rows, CsvBatch& b, size_t n, CsvApplyStats& st) {
  for (size_t i = 0; i < n; ++i) {
    b.phase[i] = model.phase(rows[i].time);
    if (model.far_outside(rows[i].time)) ++st.beyond_spin_model;
    if (b.phase[i].valid()) rows[i].params.spin_period = b.phase[i].period;
  }
}

// Runs of equal acquisition state through the kernel; each row's flags and record.
void calibrate_runs(const CalFile& cal, Calibrator& calib, CsvBatch& b, size_t n, bool model_phases,
                    CsvApplyStats& st) {
  size_t off = 0;
  while (off < n) {
    size_t end = off + 1;
    while (end < n && same_state(b.rows[end].params, b.rows[off].params) && b.rows[end].time >= b.rows[end - 1].time)
      ++end;
    const size_t len = end - off;
    const SampleParams& p = b.rows[off].params;
    TimeAxis axis;
    axis.times = std::span<const double>(b.t.data() + off, len);
    CountsView cv{std::span<const int32_t>(b.b1.data() + off, len), std::span<const int32_t>(b.b2.data() + off, len),
                  std::span<const int32_t>(b.b3.data() + off, len)};
    SslView sv{std::span<double>(b.x.data() + off, len), std::span<double>(b.y.data() + off, len),
               std::span<double>(b.z.data() + off, len)};
    const ApplyReport rep = calib.apply(cal, 1, p, axis, cv, sv, std::span<uint32_t>(b.record.data() + off, len));
    for (size_t i = off; i < end; ++i) {
      b.flags[i] = (rep.flags & (kFlagNonStandardMode | kFlagFilterCorrected)) | b.dac_flag[i];
      const size_t rec = b.record[i];
      b.cal_time[i] = cal[rec].time;
      // The spin period of the row's frame, as the daemon's: the row's own, else the record's.
      b.spin_period[i] = p.spin_period > 0 ? p.spin_period : cal[rec].spin_period;
      if (!model_phases) b.phase[i] = PhaseReference::from_pulse(b.rows[i].sun_pulse_time, b.spin_period[i]);
      // Per row, not per run: a run that spans a record change may mix records with and without drift.
      if ((rep.flags & kFlagBzDrift) && cal[rec].has_bz_drift) b.flags[i] |= kFlagBzDrift;
      if (b.t[i] < cal[0].time) b.flags[i] |= kFlagBeforeFirstRecord;
      if ((rep.flags & kFlagBzUnavailable) && b.t[i] >= kProbeEBzUnusableFrom) b.flags[i] |= kFlagBzUnavailable;
      if (b.rows[i].missing) {
        b.x[i] = b.y[i] = b.z[i] = std::numeric_limits<double>::quiet_NaN();
        b.flags[i] = kFlagMissingCount;
        ++st.missing_counts;
      }
    }
    st.nan_samples += rep.nan_samples;
    st.bz_unavailable += rep.bz_unavailable;
    if (rep.flags & kFlagFilterCorrected) st.filter_corrected += len;
    off = end;
  }
}

// The mission's spin-harmonic removal, row by row (after kr, the DAC
// correction and the cal matrix: its linear form, spin_harmonics.h). A month
// without its table stops the run: the user asked for the correction.
Status remove_harmonics(const CalFile& cal, const CalOptions& opts, const SpinHarmonicStep& h, CsvBatch& b, size_t n,
                        CsvApplyStats& st) {
  SpinHarmonicRemover remover(*h.source, h.probe, h.shadows, cal, opts);
  using Outcome = SpinHarmonicRemover::Outcome;
  for (size_t i = 0; i < n; ++i) {
    if (b.rows[i].missing) continue;
    const Outcome o = remover.remove(b.t[i], b.phase[i], b.rows[i].params, &b.x[i], &b.y[i], &b.z[i]);
    if (o == Outcome::kNoTable) return remover.table_error();
    b.flags[i] |= SpinHarmonicRemover::flag_of(o);
    ++(o == Outcome::kCorrected ? st.harmonics_corrected
       : o == Outcome::kNoPhase ? st.harmonics_no_phase
                                : st.harmonics_shadow);
  }
  return Status::ok();
}

// The daemon's causal spin-tone estimate, row by row per data type.
void live_spin_tone(const CalFile& cal, std::array<std::unique_ptr<SpinToneLive>, 3>& lives, CsvBatch& b, size_t n,
                    CsvApplyStats& st) {
  for (size_t i = 0; i < n; ++i) {
    const SampleParams& p = b.rows[i].params;
    if (lives[static_cast<size_t>(p.type)]->process_sample(p.type, b.t[i], p.rate_hz, b.spin_period[i], cal, &b.x[i],
                                                           &b.y[i], &b.stx[i], &b.sty[i])) {
      b.flags[i] |= kFlagSpinToneEstimated;
      ++st.spin_tone_corrected;
    }
  }
}

CalibratedRow row_of(const CsvBatch& b, size_t i, CalibratedCsvColumns cols) {
  CalibratedRow row;
  row.t = b.t[i];
  row.x = b.x[i];
  row.y = b.y[i];
  row.z = b.z[i];
  row.flags = b.flags[i];
  row.cal_time = b.cal_time[i];
  if (cols.spin_tone) {
    row.tone_x = b.stx[i];
    row.tone_y = b.sty[i];
  }
  return row;
}

// The products see every row in order (spin fits carry state from row to
// row); the text of the rows is independent, so it is formatted in two halves
// on two threads, each into its own part of the batch's text buffer.
Status write_batch(CsvBatch& b, size_t n, CalibratedCsvColumns cols, OfflineProducts* products, AsyncWriter* writer,
                   ThreadPool& pool) {
  if (products) {
    for (size_t i = 0; i < n; ++i) {
      b.out_rows[i] = row_of(b, i, cols);
      if (Status st = products->on_row(data_type_name(b.rows[i].params.type), b.out_rows[i], b.phase[i]); !st.is_ok())
        return st;
    }
  }
  if (!writer) return Status::ok();  // the rows went to the products' sink
  std::vector<char>& text = b.text[b.current];
  b.current ^= 1;  // the other buffer is the one the writer may still hold
  auto format = [&](size_t from, size_t to) {
    char* p = text.data() + from * kMaxCalibratedRowChars;
    for (size_t i = from; i < to; ++i) p = write_calibrated_row(p, products ? b.out_rows[i] : row_of(b, i, cols), cols);
    return static_cast<size_t>(p - (text.data() + from * kMaxCalibratedRowChars));
  };
  const size_t mid = n / 2;
  size_t first = 0, second = 0;
  pool.run([&] { first = format(0, mid); }, [&] { second = format(mid, n); });
  return writer->write(text.data(), first, text.data() + mid * kMaxCalibratedRowChars, second);
}

// Rows held for the DAC correction beyond which DacStream::settle reads ahead
// (~20 MB of rows; reached only where one series pauses while another goes on).
constexpr size_t kMaxHeld = size_t{1} << 18;

// One call of calibrate_csv: its steps' state, and the batch they work on.
struct CsvRun {
  CsvRun(const CalFile& c, const CalOptions& o, std::FILE* f, DacStream* d, SpinTonePlan* s, OfflineProducts* p,
         const SpinHarmonicStep* h)
      : cal(c), opts(o), out(f), dac(d), spin(s), products(p), harmonics(h), calib(o) {}
  const CalFile& cal;
  const CalOptions& opts;
  std::FILE* out;
  DacStream* dac;
  SpinTonePlan* spin;
  OfflineProducts* products;
  const SpinHarmonicStep* harmonics;
  const SpinModel* model = nullptr;
  bool collecting = false;
  CalibratedCsvColumns cols;
  std::array<std::unique_ptr<SpinToneLive>, 3> lives;
  Calibrator calib;
  std::unique_ptr<AsyncWriter> writer;  // with an output, when the rows are written as they come
  std::unique_ptr<CsvBatch> batch = std::make_unique<CsvBatch>();
  CsvApplyStats st;
  std::array<double, 3> last_time{};
  std::array<bool, 3> have_last{};
  std::vector<CsvSample> held;      // rows read and not yet calibrated
  std::vector<DacCorrection> corr;  // with dac: held's corrections

  // The steps over held[from, from + n).
  Status process(size_t from, size_t n) {
    CsvBatch& b = *batch;
    b.rows = std::span<const CsvSample>(held).subspan(from, n);
    b.dac = dac ? corr.data() + from : nullptr;
    if (model) take_model_phases(*model, held.data() + from, b, n, st);
    take_counts(b, n, last_time, have_last, st);
    calibrate_runs(cal, calib, b, n, model != nullptr, st);
    if (harmonics)
      if (Status h = remove_harmonics(cal, opts, *harmonics, b, n, st); !h.is_ok()) return h;
    if (collecting) {
      for (size_t i = 0; i < n; ++i)
        spin->collect(b.rows[i].params.type, b.t[i], b.x[i], b.y[i], b.z[i], b.flags[i], b.cal_time[i], b.phase[i]);
    } else {
      if (opts.spin_tone == SpinToneMode::kLive) live_spin_tone(cal, lives, b, n, st);
      if (Status w = write_batch(b, n, cols, products, writer.get(), ThreadPool::shared()); !w.is_ok()) return w;
    }
    st.samples += n;
    return Status::ok();
  }

  // Reads the next rows; returns how many leading rows of `held` are final
  // (all of them without the DAC correction, or at the end).
  Result<size_t> read_more(CsvSampleReader& in, bool* eof) {
    const size_t before = held.size();
    auto got = in.read(held, kBatch);
    if (!got.is_ok()) return got.status();
    *eof = got.value() == 0;
    if (!dac) return held.size();
    corr.resize(held.size());
    size_t ready = dac->feed(held, before, corr);
    if (*eof) {
      dac->finish();
      return held.size();
    }
    while (held.size() - ready > kMaxHeld) {
      if (Status s = dac->settle(held, corr, in); !s.is_ok()) return s;
      ready = dac->ready(held.size());
    }
    return ready;
  }

  // Forgets the first k rows of `held` (calibrated).
  void drop(size_t k) {
    held.erase(held.begin(), held.begin() + static_cast<ptrdiff_t>(k));
    if (!dac) return;
    corr.erase(corr.begin(), corr.begin() + static_cast<ptrdiff_t>(k));
    dac->drop(k);
  }
};

}  // namespace

Status calibrate_csv(const CalFile& cal, const CalOptions& opts, CsvSampleReader& in, std::FILE* out,
                     const CsvApplySteps& steps, CsvApplyStats* stats) {
  DacStream* dac = steps.dac;
  SpinTonePlan* spin = steps.spin;
  OfflineProducts* products = steps.products;
  const ProgressFn& progress = steps.progress;
  CsvRun run(cal, opts, out, dac, spin, products, steps.harmonics);
  run.model = steps.spin_model;
  run.collecting = spin && !spin->solved() && opts.spin_tone == SpinToneMode::kExact;
  run.cols = CalibratedCsvColumns{.frame = false, .spin_tone = opts.spin_tone == SpinToneMode::kLive};
  if (products) run.cols = products->columns(run.cols);
  if (opts.spin_tone == SpinToneMode::kLive)
    for (auto& l : run.lives) l = std::make_unique<SpinToneLive>();
  run.held.reserve(2 * kBatch);
  if (!run.collecting && out && std::fputs(calibrated_csv_header(run.cols).c_str(), out) < 0)
    return Status::io_error(std::string("output: write failed: ") + std::strerror(errno));
  if (!run.collecting && out) {
    run.writer = std::make_unique<AsyncWriter>([out](const char* p, size_t n) -> std::string {
      return std::fwrite(p, 1, n, out) == n ? std::string() : std::string(std::strerror(errno));
    });
  }
  Status result = Status::ok();
  for (bool eof = false; !eof && result.is_ok();) {
    auto ready = run.read_more(in, &eof);
    if (!ready.is_ok()) {
      result = ready.status();
      break;
    }
    for (size_t done = 0; done < ready.value() && result.is_ok(); done += kBatch) {
      result = run.process(done, std::min(kBatch, ready.value() - done));
      if (progress) progress(run.st, in.bytes_read());
    }
    run.drop(ready.value());
  }
  if (run.writer) {
    const Status w = run.writer->finish();  // the output complete before the caller closes it
    if (result.is_ok()) result = w;
  }
  if (dac) run.st.dac_jumps = dac->jumps();
  if (stats) *stats = run.st;
  return result;
}

}  // namespace fgmcal
