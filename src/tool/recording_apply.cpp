#include "recording_apply.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>

#include "fgmcal/frame_calibrator.h"
#include "fgmcal/raw_frame_check.h"
#include "fgmcal/recording.h"
#include "fgmcal/sequence_tracker.h"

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
    const std::string path = !a.cal_file.empty() ? a.cal_file : a.cal_dir + "/" + kProbeNames[p] + "_fgmcal.txt";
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
    std::fputs("time,bx,by,bz,flags,cal_time,probe,sequence\n", csv);
  }
  FrameCalibrator calib(a.opts, a.dac_table ? *a.dac_table : DacTable::builtin());
  uint32_t with_cal = 0;
  for (size_t p = 0; p < kNumProbes; ++p)
    if (cals[p]) with_cal |= 1u << p;
  SequenceTracker seq;
  themis::fgm::v1::RawFrame raw;
  themis::fgm::v1::SslFrame ssl;
  RecordingFrame f;
  std::string payload;
  std::map<std::string, uint64_t> rejected;
  uint64_t frames = 0, samples = 0;
  std::vector<char> line(256);
  while (reader.value().next(&f)) {
    Acceptance acc = accept_frame(f.payload.data(), f.payload.size(), a.max_samples, with_cal, &raw);
    if (const auto* rej = std::get_if<Rejection>(&acc)) {
      ++rejected[reject_name(rej->reason)];
      continue;
    }
    const auto probe = std::get<AcceptedFrame>(acc).probe;
    const SampleParams params = std::get<AcceptedFrame>(acc).params;
    // As the daemon: only accepted frames move the sequence state (the
    // receiver notes it, the worker restarts the probe's DAC series).
    if (seq.note(probe, raw.sequence()).reset) calib.reset_probe(probe);
    const CalSnapshot* cal = cals[probe].get();
    const size_t n = static_cast<size_t>(raw.b1_size());
    calib.calibrate(*cal, FrameInfo{probe, raw.sequence(), raw.start_time(), params},
                    std::span<int32_t>(raw.mutable_b1()->mutable_data(), n),
                    std::span<int32_t>(raw.mutable_b2()->mutable_data(), n),
                    std::span<int32_t>(raw.mutable_b3()->mutable_data(), n), &ssl);
    ++frames;
    samples += n;
    if (rec) {
      ssl.SerializeToString(&payload);
      Status st = rec->append(f.recv_time, kProbeNames[probe], payload.data(), payload.size());
      if (!st.is_ok()) return st;
    } else {
      for (size_t i = 0; i < n; ++i) {
        char* p = line.data();
        p = write_double(p, ssl.start_time() + static_cast<double>(i) / ssl.sample_rate());
        *p++ = ',';
        p = write_double(p, ssl.bx(static_cast<int>(i)));
        *p++ = ',';
        p = write_double(p, ssl.by(static_cast<int>(i)));
        *p++ = ',';
        p = write_double(p, ssl.bz(static_cast<int>(i)));
        p += std::snprintf(p, 16, ",%u,", ssl.flags());
        p = write_double(p, ssl.cal_time());
        p += std::snprintf(p, 48, ",%s,%llu\n", ssl.probe().c_str(), static_cast<unsigned long long>(ssl.sequence()));
        std::fwrite(line.data(), 1, static_cast<size_t>(p - line.data()), csv);
      }
    }
  }
  if (csv && std::fclose(csv) != 0) return Status::io_error(tmp + ": write failed: " + std::strerror(errno));
  rec.reset();
  if (std::rename(tmp.c_str(), a.out.c_str()) != 0)
    return Status::io_error(a.out + ": cannot rename " + tmp + ": " + std::strerror(errno));
  std::fprintf(stderr, "fgmcal apply: %llu frames, %llu samples calibrated from %s\n",
               static_cast<unsigned long long>(frames), static_cast<unsigned long long>(samples), a.in.c_str());
  for (const auto& [why, n] : rejected) {
    std::fprintf(stderr, "fgmcal apply: %llu frames skipped (%s)\n", static_cast<unsigned long long>(n), why.c_str());
  }
  if (reader.value().torn_tail()) std::fprintf(stderr, "fgmcal apply: %s\n", reader.value().tail_message().c_str());
  return Status::ok();
}

}  // namespace fgmcal
