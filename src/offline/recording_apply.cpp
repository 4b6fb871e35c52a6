#include "fgmcal/recording_apply.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <memory>

#include "collected_series.h"
#include "fgmcal/calibrated_csv.h"
#include "fgmcal/frame_calibrator.h"
#include "fgmcal/frame_products.h"
#include "fgmcal/offline_products.h"
#include "fgmcal/part_file.h"
#include "fgmcal/raw_frame_check.h"
#include "fgmcal/recording.h"
#include "fgmcal/sequence_tracker.h"
#include "fgmcal/spin_harmonic_source.h"
#include "fgmcal/spin_tone.h"
#include "fgmcal/state_cdf.h"

namespace fgmcal {

namespace {

namespace pb = themis::fgm::v1;
using Cals = std::array<std::shared_ptr<CalSnapshot>, kNumProbes>;

// Each probe's cal file (one --cal for all, or th?_fgmcal.txt in --cal-dir,
// where a probe without one is left empty: its frames are skipped as no_cal).
Result<Cals> load_cals(const RecordingApplyArgs& a) {
  Cals cals{};
  for (size_t p = 0; p < kNumProbes; ++p) {
    const std::string path = !a.cal_file.empty() ? a.cal_file : cal_file_path(a.cal_dir, p);
    CalParseOptions po;
    po.probe = !a.cal_file.empty() ? a.probe : static_cast<int>(p);
    po.bz_drift_probe_e_only = a.opts.bz_drift_probe_e_only;
    auto c = CalFile::load(path, po);
    if (!c.is_ok()) {
      if (!a.cal_file.empty()) return c.status();
      continue;
    }
    auto snap = std::make_shared<CalSnapshot>();
    snap->file = std::move(c.value());
    snap->version = 1;
    const size_t slash = path.find_last_of('/');
    snap->file_name = slash == std::string::npos ? path : path.substr(slash + 1);
    cals[p] = std::move(snap);
  }
  return cals;
}

// What one pass over the recording met besides its frames.
struct PassReport {
  std::map<std::string, uint64_t> rejected;  // frames skipped, by reason
  std::string torn;                          // the torn tail's message, if any
  uint64_t harmonics_corrected = 0, harmonics_no_phase = 0, harmonics_shadow = 0;
};

// Every accepted frame of the recording, calibrated as the daemon does (the
// same acceptance, sequence rule and FrameCalibrator), in order, handed to
// fn(frame, probe, ssl, live tone x, live tone y, the frame's phase reference).
template <typename Fn>
Status for_each_frame(const RecordingApplyArgs& a, const Cals& cals, const SpinModels& spin_models, PassReport* report,
                      const Fn& fn) {
  auto rd = RecordingReader::open(a.in);
  if (!rd.is_ok()) return rd.status();
  uint32_t with_cal = 0;
  for (size_t p = 0; p < kNumProbes; ++p)
    if (cals[p]) with_cal |= 1u << p;
  FrameCalibrator calib(a.opts, a.dac_table ? *a.dac_table : DacTable::builtin());
  // Each pass has its own source: the tables are read again, as on a fresh run.
  std::unique_ptr<SpinHarmonicSource> harmonics;
  if (!a.spin_harmonics.empty()) {
    harmonics = std::make_unique<SpinHarmonicSource>(a.spin_harmonics);
    calib.set_spin_harmonics(harmonics.get(), a.shadows);
  }
  std::array<const SpinModel*, kNumProbes> models{};
  for (size_t p = 0; p < kNumProbes; ++p) models[p] = spin_models[p].get();
  calib.set_spin_models(models, SpinModelSource::kModel);
  SequenceTracker seq;
  pb::RawFrame raw;
  RawFrameView view;
  std::vector<int32_t> counts[3];
  pb::SslFrame ssl;
  RecordingFrame f;
  report->rejected.clear();
  report->harmonics_corrected = report->harmonics_no_phase = report->harmonics_shadow = 0;
  while (rd.value().next(&f)) {
    Acceptance acc = accept_frame(f.payload.data(), f.payload.size(), a.max_samples, with_cal, &raw, &view);
    if (const auto* rej = std::get_if<Rejection>(&acc)) {
      ++report->rejected[reject_name(rej->reason)];
      continue;
    }
    const auto probe = std::get<AcceptedFrame>(acc).probe;
    const SampleParams params = std::get<AcceptedFrame>(acc).params;
    // As the daemon: only accepted frames move the sequence state (the
    // receiver notes it, the worker restarts the probe's DAC series).
    if (seq.note(probe, view.sequence).reset) calib.reset_probe(probe);
    const size_t n = view.n[0];
    // The counts into writable, aligned storage (the DAC correction rewrites them), as the receiver does.
    for (int c = 0; c < 3; ++c) {
      counts[c].resize(n);
      view.copy_counts(c, counts[c].data());
    }
    const FrameCalibrator::Report rep =
        calib.calibrate(*cals[probe], FrameInfo{probe, view.sequence, view.start_time, params, view.sun_pulse_time},
                        std::span<int32_t>(counts[0].data(), n), std::span<int32_t>(counts[1].data(), n),
                        std::span<int32_t>(counts[2].data(), n), &ssl);
    // Offline a month without a table stops the run, naming it (the daemon publishes such frames uncorrected).
    if (!rep.harmonics.is_ok()) return rep.harmonics;
    report->harmonics_corrected += rep.harmonics_corrected;
    report->harmonics_no_phase += rep.harmonics_no_phase;
    report->harmonics_shadow += rep.harmonics_shadow;
    if (Status st = fn(f, probe, ssl, calib.last_tone_x(n), calib.last_tone_y(n), rep.phases); !st.is_ok()) return st;
  }
  report->torn = rd.value().torn_tail() ? rd.value().tail_message() : std::string();
  return Status::ok();
}

// The exact spin-tone removal needs each probe's and data type's whole
// series: a first pass collects them (t, x, y), the mission's algorithm runs
// over each, the second pass subtracts the offsets in the same order.
struct ToneSeries {
  CollectedSeries s;
  size_t at = 0;  // next sample of the second pass
};

Status solve_spin_tone(const RecordingApplyArgs& a, const Cals& cals, const SpinModels& models,
                       std::vector<ToneSeries>& series) {
  PassReport ignored;
  Status st = for_each_frame(a, cals, models, &ignored,
                             [&](const RecordingFrame&, uint8_t probe, const pb::SslFrame& ssl, std::span<const double>,
                                 std::span<const double>, const FramePhases&) {
                               CollectedSeries& s = series[probe * 3 + static_cast<size_t>(ssl.datatype())].s;
                               for (int i = 0; i < ssl.bx_size(); ++i) {
                                 s.t.push_back(frame_sample_time(ssl, i));
                                 s.x.push_back(ssl.bx(i));
                                 s.y.push_back(ssl.by(i));
                               }
                               return Status::ok();
                             });
  if (!st.is_ok()) return st;
  for (size_t k = 0; k < series.size(); ++k) {
    CollectedSeries& s = series[k].s;
    if (s.size() == 0) continue;
    remove_spin_tone(s, static_cast<DataType>(k % 3), cals[k / 3]->file);
    s.release_samples();
  }
  return Status::ok();
}

// Subtracts the solved offsets from the frame (second pass); returns per row
// whether it was corrected.
void subtract_spin_tone(ToneSeries& ts, pb::SslFrame& ssl, std::vector<uint8_t>& row_tone) {
  const CollectedSeries& s = ts.s;
  size_t& at = ts.at;
  const size_t n = static_cast<size_t>(ssl.bx_size());
  ssl.mutable_spin_tone_x()->Resize(static_cast<int>(n), 0.0);
  ssl.mutable_spin_tone_y()->Resize(static_cast<int>(n), 0.0);
  bool any = false;
  for (size_t i = 0; i < n && at < s.tone_x.size(); ++i, ++at) {
    const int ii = static_cast<int>(i);
    ssl.set_bx(ii, ssl.bx(ii) - s.tone_x[at]);
    ssl.set_by(ii, ssl.by(ii) - s.tone_y[at]);
    ssl.set_spin_tone_x(ii, s.tone_x[at]);
    ssl.set_spin_tone_y(ii, s.tone_y[at]);
    row_tone[i] = s.tone_mask[at];
    any = any || s.tone_mask[at];
  }
  if (any) ssl.set_flags(ssl.flags() | kFlagSpinTone);
}

// How a frame's rows are written: the columns, the products (may be null).
struct RowOutput {
  std::FILE* csv;
  bool exact;
  CalibratedCsvColumns cols;
  OfflineProducts* products;
};

// The frame's rows as calibrated CSV: the frame's flags, the spin-tone bit
// only where that row was corrected; the products take each row in order.
Status write_rows(const RowOutput& o, const pb::SslFrame& ssl, const std::vector<uint8_t>& row_tone,
                  std::span<const double> live_x, std::span<const double> live_y, const FramePhases& phases) {
  const uint32_t tone_bits = kFlagSpinTone | kFlagSpinToneEstimated;
  const std::string series = ssl.probe() + "_" + data_type_name(static_cast<DataType>(ssl.datatype()));
  char line[kMaxCalibratedRowChars];
  for (size_t i = 0; i < row_tone.size(); ++i) {
    const int ii = static_cast<int>(i);
    CalibratedRow row;
    row.t = frame_sample_time(ssl, ii);
    row.x = ssl.bx(ii);
    row.y = ssl.by(ii);
    row.z = ssl.bz(ii);
    row.flags = (ssl.flags() & ~tone_bits) | (row_tone[i] ? (ssl.flags() & tone_bits) : 0u);
    row.cal_time = ssl.cal_time();
    row.probe = ssl.probe();
    row.sequence = ssl.sequence();
    if (o.cols.spin_tone) {
      row.tone_x = o.exact ? ssl.spin_tone_x(ii) : live_x[i];
      row.tone_y = o.exact ? ssl.spin_tone_y(ii) : live_y[i];
    }
    if (o.products) {
      if (Status st = o.products->on_row(series, row, phases.at(i)); !st.is_ok()) return st;
    }
    if (!o.csv) continue;  // a recording output: only the products' files
    const char* end = write_calibrated_row(line, row, o.cols);
    const size_t len = static_cast<size_t>(end - line);
    if (std::fwrite(line, 1, len, o.csv) != len)
      return Status::io_error(std::string("write failed: ") + std::strerror(errno));
  }
  return Status::ok();
}

}  // namespace

Status apply_recording(const RecordingApplyArgs& a, ProductStats* product_stats) {
  auto reader = RecordingReader::open(a.in);
  if (!reader.is_ok()) return reader.status();
  if (reader.value().kind() != RecordingKind::kRaw) {
    return Status::invalid_argument(a.in + ": a recording of SSL frames, not raw frames");
  }
  auto loaded = load_cals(a);
  if (!loaded.is_ok()) return loaded.status();
  const Cals& cals = loaded.value();
  SpinModels models{};
  if (!a.state.empty()) {
    auto m = load_spin_models(a.state, a.spin_model_opts);
    if (!m.is_ok()) return m.status();
    models = m.value();
  }
  const bool exact = a.opts.spin_tone == SpinToneMode::kExact;
  const bool tone_columns = exact || a.opts.spin_tone == SpinToneMode::kLive;
  std::vector<ToneSeries> series(kNumProbes * 3);
  if (exact) {
    if (Status st = solve_spin_tone(a, cals, models, series); !st.is_ok()) return st;
  }
  // Written as <out>.part and renamed at the end (PartFile): a failed run leaves no partial output.
  PartFile part;
  std::unique_ptr<RecordingWriter> rec;
  if (a.out_recording) {
    part = PartFile::named(a.out);
    auto w = RecordingWriter::create(part.part(), RecordingKind::kSsl, false, profile_name(a.opts.profile));
    if (!w.is_ok()) return w.status();
    rec = std::make_unique<RecordingWriter>(std::move(w.value()));
  } else {
    auto p = PartFile::open(a.out);
    if (!p.is_ok()) return p.status();
    part = std::move(p.value());
  }
  const std::string& tmp = part.part();
  OfflineProducts products(a.products);
  RowOutput out{part.file(), exact, products.columns({.frame = true, .spin_tone = tone_columns}),
                a.products.any() ? &products : nullptr};
  if (part.file() && std::fputs(calibrated_csv_header(out.cols).c_str(), part.file()) < 0)
    return Status::io_error(tmp + ": write failed: " + std::strerror(errno));
  const auto fail = [&](Status st) {
    rec.reset();
    part.abandon();
    products.abandon();
    return st;
  };
  std::vector<uint8_t> row_tone;
  std::string payload;
  uint64_t frames = 0, samples = 0, tone_corrected = 0;
  PassReport report;
  Status st =
      for_each_frame(a, cals, models, &report,
                     [&](const RecordingFrame& f, uint8_t probe, pb::SslFrame& ssl, std::span<const double> live_x,
                         std::span<const double> live_y, const FramePhases& phases) {
                       const size_t n = static_cast<size_t>(ssl.bx_size());
                       row_tone.assign(n, 0);
                       if (exact) {
                         subtract_spin_tone(series[probe * 3 + static_cast<size_t>(ssl.datatype())], ssl, row_tone);
                       } else if (!live_x.empty() && (ssl.flags() & kFlagSpinToneEstimated)) {
                         for (size_t i = 0; i < n; ++i) row_tone[i] = live_x[i] != 0.0 || live_y[i] != 0.0;
                       }
                       for (uint8_t m : row_tone) tone_corrected += m;
                       ++frames;
                       samples += n;
                       if (rec) {
                         ssl.SerializeToString(&payload);
                         if (Status ap = rec->append(f.recv_time, kProbeNames[probe], payload.data(), payload.size());
                             !ap.is_ok() || !out.products)
                           return ap;
                       }
                       if (Status wr = write_rows(out, ssl, row_tone, live_x, live_y, phases); !wr.is_ok())
                         return Status::io_error(tmp + ": " + wr.message());
                       return Status::ok();
                     });
  if (!st.is_ok()) return fail(st);
  rec.reset();  // closes the recording
  if (Status ps = products.finish(); !ps.is_ok()) return fail(ps);
  if (product_stats) *product_stats = products.stats();
  if (Status cs = part.commit(); !cs.is_ok()) return fail(cs);
  std::fprintf(stderr,
               "fgmcal apply: %llu frames, %llu samples calibrated from %s (spin tone %s: %llu samples corrected)\n",
               static_cast<unsigned long long>(frames), static_cast<unsigned long long>(samples), a.in.c_str(),
               spin_tone_mode_name(a.opts.spin_tone), static_cast<unsigned long long>(tone_corrected));
  if (!report.torn.empty()) std::fprintf(stderr, "fgmcal apply: %s\n", report.torn.c_str());
  if (!a.spin_harmonics.empty()) {
    std::fprintf(stderr,
                 "fgmcal apply: spin harmonics from %s: %llu samples corrected, %llu without a phase reference, %llu "
                 "in shadow\n",
                 a.spin_harmonics.c_str(), static_cast<unsigned long long>(report.harmonics_corrected),
                 static_cast<unsigned long long>(report.harmonics_no_phase),
                 static_cast<unsigned long long>(report.harmonics_shadow));
  }
  for (const auto& [why, n] : report.rejected) {
    std::fprintf(stderr, "fgmcal apply: %llu frames skipped (%s)\n", static_cast<unsigned long long>(n), why.c_str());
  }
  return Status::ok();
}

}  // namespace fgmcal
