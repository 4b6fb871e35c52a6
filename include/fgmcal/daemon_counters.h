// DaemonCounters: every event fgmcald counts (F Prime style: bad telemetry is
// a counted event, never a crash). Each counter is written by one thread and
// read by others (the stats reporter, /metrics). The counters are relaxed
// atomics and imply no ordering, with one exception: `cal_version` is a
// release/acquire hand-off (the cal watcher stores it with release once the
// registry holds the snapshot; the receiver loads it with acquire to accept a
// probe's frames, so the worker then finds that snapshot).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fgmcal/probe.h"
#include "fgmcal/reject.h"

namespace fgmcal {

struct DaemonCounters {
  using C = std::atomic<uint64_t>;
  C messages_in{0}, frames_in{0}, samples_in{0}, frames_out{0}, samples_out{0}, bytes_in{0};
  std::array<C, kRejectReasons> rejects{};
  C dropped_oldest{0}, dropped_newest{0}, ring_full_waits{0}, output_waits{0}, output_errors{0};
  C ring_high_water{0};
  C reloads_ok{0}, reloads_failed{0};
  C peer_disconnects{0};
  C input_reconnects{0};                 // connect mode: new connections made after a disconnect
  C input_errors{0};                     // receive calls on the input socket that failed (a ZeroMQ error), retried
  C shutdown_undelivered{0};             // frames accepted but not published because shutdown.timeout_s ran out
  C dsl_frames_out{0}, dsl_no_phase{0};  // despin stage (output.coordinates has "dsl")
  std::array<C, kNumProbes> dsl_frames_out_per_probe{};
  // The same events by probe (the totals above stay for the log line and JSON).
  std::array<C, kNumProbes> dropped_oldest_per_probe{}, dropped_newest_per_probe{};
  std::array<C, kNumProbes> reloads_ok_per_probe{}, reloads_failed_per_probe{};
  std::array<C, kNumProbes> dsl_samples_out_per_probe{};
  // Gauge: unix time of the newest SSL sample published, per probe (the bits
  // of a double; 0 = none yet), so that an alert can fire on a silent probe.
  std::array<C, kNumProbes> last_sample_time_bits{};
  void note_last_sample_time(size_t probe, double t);
  std::array<C, kNumProbes> frames_per_probe{};
  std::array<C, kNumProbes> samples_per_probe{};
  std::array<C, kNumProbes> frames_out_per_probe{};
  std::array<C, kNumProbes> samples_out_per_probe{};
  C ring_depth{0};  // gauge: frames queued after the last push/pop
  // Steady-clock nanoseconds of the last input message (0 = none since start).
  C last_input_ns{0};
  C started_ns{0};  // steady-clock nanoseconds at start (set by the owner)
  // Seconds since the last input message (since start if none), for /healthz and /metrics.
  double input_idle_seconds() const;
  C auth_denied{0};           // CURVE clients refused by the ZAP handler
  C auth_list_errors{0};      // allow-list problems: malformed lines skipped, a list missing or unreadable
  C auth_connections_cut{0};  // sockets replaced after a revocation (their open connections cut)
  C auth_handshake_failed_input{0}, auth_handshake_failed_output{0};  // failed handshakes, ZAP or before it
  C worker_heartbeat{0};  // advances every worker loop turn (watchdog, /healthz)
  // In-daemon latency, receive -> publish, as a Prometheus histogram.
  static constexpr std::array<double, 12> kLatencyBounds = {1e-5, 2.5e-5, 5e-5, 1e-4, 2.5e-4, 5e-4,
                                                            1e-3, 2.5e-3, 5e-3, 1e-2, 5e-2,   1e-1};
  std::array<C, kLatencyBounds.size() + 1> latency_buckets{};  // last = +Inf (non-cumulative here)
  C latency_sum_ns{0};
  void observe_latency(double seconds);
  std::array<C, kNumProbes> seq_gaps{};        // frames missing according to sequence numbers
  std::array<C, kNumProbes> seq_gap_events{};  // number of gaps
  std::array<C, kNumProbes> seq_resets{};      // sequence went backwards (source restart)
  // Release/acquire (the header comment): non-zero once the probe's cal file is in the registry.
  std::array<C, kNumProbes> cal_version{};
  // Mission processing (spedas profile).
  std::array<C, kNumProbes> dac_jumps{};            // DAC jumps corrected (a component's correction became non-zero)
  std::array<C, kNumProbes> dac_corrections{};      // component samples given a non-zero DAC correction
  std::array<C, kNumProbes> bz_unavailable{};       // probe-E samples whose Bz is NaN (sensor unusable)
  std::array<C, kNumProbes> spin_tone_estimated{};  // samples with the live spin-tone estimate subtracted
  // Products (output.coordinates gse/gsm, output.spin_fits, attitude.file).
  std::array<C, kNumProbes> gse_frames_out_per_probe{}, gsm_frames_out_per_probe{};
  std::array<C, kNumProbes> spin_fits_out_per_probe{};
  C geo_outside_attitude{0};  // frames not wholly inside the attitude's span: no GSE/GSM
  C geo_no_attitude{0};       // frames with no attitude loaded: no GSE/GSM
  C spin_fit_overflows{0};    // spins with more samples than a fitter holds (reported with npoints 0)
  C attitude_reloads_ok{0}, attitude_reloads_failed{0};
  C attitude_version{0};  // gauge: version of the attitude file in service (0 = none)
  // The spin model (spin_model.file).
  C spin_model_frames{0};        // frames whose phase and spin period came from the model
  C spin_model_extrapolated{0};  // samples more than 1 h outside the model (extrapolated as SPEDAS)
  C spin_model_reloads_ok{0}, spin_model_reloads_failed{0};
  C spin_model_version{0};  // gauge: version of the spin model in service (0 = none)
  // Spin harmonics (calibration.spin_harmonics).
  std::array<C, kNumProbes> harmonics_corrected{};                      // samples with the spin harmonics removed
  C harmonics_no_phase{0}, harmonics_shadow{0}, harmonics_no_table{0};  // samples left uncorrected, by reason
  C harmonics_reloads_ok{0}, harmonics_reloads_failed{0};
  C harmonics_version{0};  // gauge: version of the tables in service (0 = none)

  void add_reject(Reject r) { rejects[static_cast<size_t>(r)].fetch_add(1, std::memory_order_relaxed); }
  uint64_t rejects_total() const;
  void note_ring_depth(uint64_t depth);

  // One line for the periodic log: nonzero drops/rejects only.
  std::string summary_line() const;
  // All counters as one JSON object.
  std::string to_json() const;
  // Prometheus text exposition (version 0.0.4).
  std::string to_prometheus() const;
};

}  // namespace fgmcal
