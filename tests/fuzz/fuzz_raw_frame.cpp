// libFuzzer: RawFrame decode + validation + calibration of what is accepted.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "fgm.pb.h"
#include "fgmcal/calibrator.h"
#include "fgmcal/raw_frame_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const fgmcal::CalFile cal = [] {
    auto r = fgmcal::CalFile::parse(
        "2024-01-01T00:00:00Z 3.61 11.00 5.35 0.08291 -0.0032 -0.99635 -0.00041 -1 0.00116 -0.99654 -0.00292 "
        "-0.08448 3.0 0.5 0.2\n2024-01-01T00:00:10Z 1 2 3 1 0 0 0 1 0 0 0 1 2.5\n",
        "fuzz");
    return r.value();
  }();
  static fgmcal::Calibrator calib;
  static std::vector<double> x(4096), y(4096), z(4096);
  themis::fgm::v1::RawFrame raw;
  const bool parsed = raw.ParseFromArray(data, static_cast<int>(size));
  // The in-place decode (fgmcald's receiver) reads exactly what the parser
  // reads, or declines and leaves the payload to it.
  fgmcal::RawFrameView v;
  if (fgmcal::decode_raw_frame_in_place(data, size, &v)) {
    if (!parsed) __builtin_trap();
    const fgmcal::RawFrameView w = fgmcal::view_of(raw);
    if (v.probe != w.probe || v.header != w.header || v.datatype != w.datatype || v.sequence != w.sequence ||
        std::memcmp(&v.start_time, &w.start_time, 8) || std::memcmp(&v.sample_rate, &w.sample_rate, 8) ||
        std::memcmp(&v.spin_period, &w.spin_period, 8) || std::memcmp(&v.sun_pulse_time, &w.sun_pulse_time, 8) ||
        v.range != w.range || v.mode != w.mode || v.filter != w.filter) {
      __builtin_trap();
    }
    for (int c = 0; c < 3; ++c) {
      if (v.n[c] != w.n[c] || (v.n[c] && std::memcmp(v.counts[c], w.counts[c], v.n[c] * 4))) __builtin_trap();
    }
  }
  if (!parsed) return 0;
  fgmcal::SampleParams p;
  std::string detail;
  if (fgmcal::check_raw_frame(raw, 4096, &p, &detail) != fgmcal::Reject::kAccepted) return 0;
  const size_t n = static_cast<size_t>(raw.b1_size());
  const fgmcal::CountsView in{std::span<const int32_t>(raw.b1().data(), n),
                              std::span<const int32_t>(raw.b2().data(), n),
                              std::span<const int32_t>(raw.b3().data(), n)};
  const fgmcal::ApplyReport rep =
      calib.apply(cal, 1, p, fgmcal::TimeAxis{raw.start_time(), p.rate_hz, {}}, in, {x, y, z});
  // What an accepted frame guarantees: one record at least, no more than the
  // file has; standard mode finite everywhere (finite counts, finite record),
  // non-standard mode NaN everywhere and counted.
  if (rep.records_used < 1 || rep.records_used > cal.size() || rep.first_record >= cal.size()) __builtin_trap();
  for (size_t i = 0; i < n; ++i) {
    const bool finite = std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(z[i]);
    const bool nan = std::isnan(x[i]) && std::isnan(y[i]) && std::isnan(z[i]);
    if (p.mode == 0 ? !finite : !nan) __builtin_trap();
  }
  if ((p.mode != 0) != (rep.nan_samples == n)) __builtin_trap();
  return 0;
}
