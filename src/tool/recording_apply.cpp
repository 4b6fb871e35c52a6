#include "recording_apply.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>

#include "fgmcal/calibrated_csv.h"
#include "fgmcal/frame_calibrator.h"
#include "fgmcal/raw_frame_check.h"
#include "fgmcal/recording.h"
#include "fgmcal/sequence_tracker.h"
#include "fgmcal/spin_tone.h"

namespace fgmcal {

Status apply_recording(const RecordingApplyArgs& a) {
  auto reader = RecordingReader::open(a.in);
  if (!reader.is_ok()) return reader.status();
  if (reader.value().kind() != RecordingKind::kRaw) {
    return Status::invalid_argument(a.in + ": a recording of SSL frames, not raw frames");
  }
  std::array<std::shared_ptr<CalSnapshot>, kNumProbes> cals{};
  std::string why_missing[kNumProbes];
  for (size_t p = 0; p < kNumProbes; ++p) {
    const std::string path = !a.cal_file.empty() ? a.cal_file : cal_file_path(a.cal_dir, p);
    CalParseOptions po;
    po.probe = !a.cal_file.empty() ? a.probe : static_cast<int>(p);
    po.bz_drift_probe_e_only = a.opts.bz_drift_probe_e_only;
    auto c = CalFile::load(path, po);
    if (!c.is_ok()) {
      if (!a.cal_file.empty()) return c.status();
      why_missing[p] = c.status().message();
      continue;
    }
    auto snap = std::make_shared<CalSnapshot>();
    snap->file = std::move(c.value());
    snap->version = 1;
    const size_t slash = path.find_last_of('/');
    snap->file_name = slash == std::string::npos ? path : path.substr(slash + 1);
    cals[p] = std::move(snap);
  }
  std::FILE* csv = nullptr;
  std::unique_ptr<RecordingWriter> rec;
  const std::string tmp = a.out + ".part";
  if (a.out_recording) {
    auto w = RecordingWriter::create(tmp, RecordingKind::kSsl, false, profile_name(a.opts.profile));
    if (!w.is_ok()) return w.status();
    rec = std::make_unique<RecordingWriter>(std::move(w.value()));
  } else {
    csv = std::fopen(tmp.c_str(), "wb");
    if (!csv) return Status::io_error(tmp + ": cannot open for writing: " + std::strerror(errno));
    std::fputs(calibrated_csv_header({.frame = true, .spin_tone = a.opts.spin_tone != SpinToneMode::kOff}).data(), csv);
  }
  uint32_t with_cal = 0;
  for (size_t p = 0; p < kNumProbes; ++p)
    if (cals[p]) with_cal |= 1u << p;
  std::map<std::string, uint64_t> rejected;
  uint64_t frames = 0, samples = 0, tone_corrected = 0;
  std::string torn;
  // Every accepted frame of the recording, calibrated as the daemon does
  // (the same validation, sequence rule and FrameCalibrator), in order.
  const auto for_each_frame = [&](const auto& fn) -> Status {
    auto rd = RecordingReader::open(a.in);
    if (!rd.is_ok()) return rd.status();
    FrameCalibrator calib(a.opts, a.dac_table ? *a.dac_table : DacTable::builtin());
    SequenceTracker seq;
    themis::fgm::v1::RawFrame raw;
    RawFrameView view;
    std::vector<int32_t> counts[3];
    themis::fgm::v1::SslFrame ssl;
    RecordingFrame f;
    rejected.clear();
    while (rd.value().next(&f)) {
      Acceptance acc = accept_frame(f.payload.data(), f.payload.size(), a.max_samples, with_cal, &raw, &view);
      if (const auto* rej = std::get_if<Rejection>(&acc)) {
        ++rejected[reject_name(rej->reason)];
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
      calib.calibrate(*cals[probe], FrameInfo{probe, view.sequence, view.start_time, params},
                      std::span<int32_t>(counts[0].data(), n), std::span<int32_t>(counts[1].data(), n),
                      std::span<int32_t>(counts[2].data(), n), &ssl);
      Status st = fn(f, probe, ssl, calib.last_tone_x(n), calib.last_tone_y(n));
      if (!st.is_ok()) return st;
    }
    torn = rd.value().torn_tail() ? rd.value().tail_message() : std::string();
    return Status::ok();
  };
  const auto sample_time = [](const themis::fgm::v1::SslFrame& ssl, size_t i) {
    return ssl.start_time() + static_cast<double>(i) / ssl.sample_rate();
  };

  // The exact spin-tone removal: a first pass collects each probe's and data
  // type's calibrated series, the mission's algorithm runs over each, the
  // second pass subtracts the offsets in the same order.
  const bool exact = a.opts.spin_tone == SpinToneMode::kExact;
  struct Series {
    std::vector<double> t, x, y, ox, oy;
    std::vector<uint8_t> mask;
    size_t at = 0;
  };
  std::vector<Series> series(kNumProbes * 3);
  if (exact) {
    Status st = for_each_frame([&](const RecordingFrame&, uint8_t probe, const themis::fgm::v1::SslFrame& ssl,
                                   std::span<const double>, std::span<const double>) {
      Series& s = series[probe * 3 + static_cast<size_t>(ssl.datatype())];
      for (int i = 0; i < ssl.bx_size(); ++i) {
        s.t.push_back(sample_time(ssl, static_cast<size_t>(i)));
        s.x.push_back(ssl.bx(i));
        s.y.push_back(ssl.by(i));
      }
      return Status::ok();
    });
    if (!st.is_ok()) return st;
    for (size_t k = 0; k < series.size(); ++k) {
      Series& s = series[k];
      if (s.t.empty()) continue;
      s.ox.resize(s.t.size());
      s.oy.resize(s.t.size());
      s.mask.resize(s.t.size());
      remove_spin_tone_exact(s.t, s.x, s.y, static_cast<DataType>(k % 3), cals[k / 3]->file, s.ox, s.oy, s.mask);
      std::vector<double>().swap(s.t);
      std::vector<double>().swap(s.x);
      std::vector<double>().swap(s.y);
    }
  }
  std::vector<uint8_t> row_tone;
  std::string payload;
  std::vector<char> line(kMaxCalibratedRowChars);
  const bool tone_columns = exact || a.opts.spin_tone == SpinToneMode::kLive;
  Status st = for_each_frame([&](const RecordingFrame& f, uint8_t probe, themis::fgm::v1::SslFrame& ssl,
                                 std::span<const double> live_x, std::span<const double> live_y) {
    const size_t n = static_cast<size_t>(ssl.bx_size());
    row_tone.assign(n, 0);
    if (exact) {
      Series& s = series[probe * 3 + static_cast<size_t>(ssl.datatype())];
      ssl.mutable_spin_tone_x()->Resize(static_cast<int>(n), 0.0);
      ssl.mutable_spin_tone_y()->Resize(static_cast<int>(n), 0.0);
      bool any = false;
      for (size_t i = 0; i < n && s.at < s.ox.size(); ++i, ++s.at) {
        const int ii = static_cast<int>(i);
        ssl.set_bx(ii, ssl.bx(ii) - s.ox[s.at]);
        ssl.set_by(ii, ssl.by(ii) - s.oy[s.at]);
        ssl.set_spin_tone_x(ii, s.ox[s.at]);
        ssl.set_spin_tone_y(ii, s.oy[s.at]);
        row_tone[i] = s.mask[s.at];
        any = any || s.mask[s.at];
      }
      if (any) ssl.set_flags(ssl.flags() | kFlagSpinTone);
    } else if (!live_x.empty() && (ssl.flags() & kFlagSpinToneEstimated)) {
      for (size_t i = 0; i < n; ++i) row_tone[i] = live_x[i] != 0.0 || live_y[i] != 0.0;
    }
    for (uint8_t m : row_tone) tone_corrected += m;
    ++frames;
    samples += n;
    if (rec) {
      ssl.SerializeToString(&payload);
      return rec->append(f.recv_time, kProbeNames[probe], payload.data(), payload.size());
    }
    // Per row: the frame's flags, the spin-tone bit only where that row was corrected.
    const uint32_t tone_bits = kFlagSpinTone | kFlagSpinToneEstimated;
    for (size_t i = 0; i < n; ++i) {
      const int ii = static_cast<int>(i);
      CalibratedRow row;
      row.t = sample_time(ssl, i);
      row.x = ssl.bx(ii);
      row.y = ssl.by(ii);
      row.z = ssl.bz(ii);
      row.flags = (ssl.flags() & ~tone_bits) | (row_tone[i] ? (ssl.flags() & tone_bits) : 0u);
      row.cal_time = ssl.cal_time();
      row.probe = ssl.probe();
      row.sequence = ssl.sequence();
      if (tone_columns) {
        row.tone_x = exact ? ssl.spin_tone_x(ii) : live_x[i];
        row.tone_y = exact ? ssl.spin_tone_y(ii) : live_y[i];
      }
      const char* end = write_calibrated_row(line.data(), row, {.frame = true, .spin_tone = tone_columns});
      std::fwrite(line.data(), 1, static_cast<size_t>(end - line.data()), csv);
    }
    return Status::ok();
  });
  if (!st.is_ok()) return st;
  if (csv && std::fclose(csv) != 0) return Status::io_error(tmp + ": write failed: " + std::strerror(errno));
  rec.reset();
  if (std::rename(tmp.c_str(), a.out.c_str()) != 0)
    return Status::io_error(a.out + ": cannot rename " + tmp + ": " + std::strerror(errno));
  std::fprintf(stderr,
               "fgmcal apply: %llu frames, %llu samples calibrated from %s (spin tone %s: %llu samples corrected)\n",
               static_cast<unsigned long long>(frames), static_cast<unsigned long long>(samples), a.in.c_str(),
               spin_tone_mode_name(a.opts.spin_tone), static_cast<unsigned long long>(tone_corrected));
  if (!torn.empty()) std::fprintf(stderr, "fgmcal apply: %s\n", torn.c_str());
  for (const auto& [why, n] : rejected) {
    std::fprintf(stderr, "fgmcal apply: %llu frames skipped (%s)\n", static_cast<unsigned long long>(n), why.c_str());
  }
  return Status::ok();
}

}  // namespace fgmcal
