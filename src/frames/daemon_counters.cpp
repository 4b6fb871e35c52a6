#include "fgmcal/daemon_counters.h"

#include <bit>
#include <chrono>
#include <cstdio>
#include <string>

namespace fgmcal {

uint64_t DaemonCounters::rejects_total() const {
  uint64_t t = 0;
  for (const auto& r : rejects) t += r.load(std::memory_order_relaxed);
  return t;
}

void DaemonCounters::note_ring_depth(uint64_t depth) {
  uint64_t cur = ring_high_water.load(std::memory_order_relaxed);
  while (depth > cur && !ring_high_water.compare_exchange_weak(cur, depth, std::memory_order_relaxed)) {
  }
}

namespace {
uint64_t v(const std::atomic<uint64_t>& a) {
  return a.load(std::memory_order_relaxed);
}
}  // namespace

double DaemonCounters::input_idle_seconds() const {
  const uint64_t last = last_input_ns.load(std::memory_order_relaxed);
  const uint64_t since = last ? last : started_ns.load(std::memory_order_relaxed);
  const auto now = static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  return now > since ? static_cast<double>(now - since) * 1e-9 : 0.0;
}

void DaemonCounters::note_last_sample_time(size_t probe, double t) {
  last_sample_time_bits[probe].store(std::bit_cast<uint64_t>(t), std::memory_order_relaxed);
}

void DaemonCounters::observe_latency(double seconds) {
  size_t i = 0;
  while (i < kLatencyBounds.size() && seconds > kLatencyBounds[i]) ++i;
  latency_buckets[i].fetch_add(1, std::memory_order_relaxed);
  latency_sum_ns.fetch_add(static_cast<uint64_t>(seconds * 1e9), std::memory_order_relaxed);
}

namespace {

// Every plain counter, declared once: its JSON key (the stats file, the log's
// final line) and its Prometheus family with labels. nullptr leaves a row out
// of one of the two. Consecutive rows of one family share its HELP and TYPE
// (the exposition format wants a family's lines together).
using C = DaemonCounters::C;
struct ScalarRow {
  const char* json;
  const char* family;
  const char* type;
  const char* help;
  const char* labels;
  C DaemonCounters::*member;
};
constexpr ScalarRow kScalars[] = {
    {"messages_in", "fgmcald_messages_in_total", "counter", "ZeroMQ messages received on the input", "",
     &DaemonCounters::messages_in},
    {"bytes_in", "fgmcald_input_bytes_total", "counter", "Payload bytes received on the input", "",
     &DaemonCounters::bytes_in},
    {"frames_in", nullptr, nullptr, nullptr, nullptr, &DaemonCounters::frames_in},
    {"samples_in", nullptr, nullptr, nullptr, nullptr, &DaemonCounters::samples_in},
    {"frames_out", nullptr, nullptr, nullptr, nullptr, &DaemonCounters::frames_out},
    {"samples_out", nullptr, nullptr, nullptr, nullptr, &DaemonCounters::samples_out},
    {"dsl_frames_out", nullptr, nullptr, nullptr, nullptr, &DaemonCounters::dsl_frames_out},
    {"dropped_oldest", nullptr, nullptr, nullptr, nullptr, &DaemonCounters::dropped_oldest},
    {"dropped_newest", nullptr, nullptr, nullptr, nullptr, &DaemonCounters::dropped_newest},
    {"ring_full_waits", "fgmcald_ring_full_waits_total", "counter", "Times the receiver found the ring full", "",
     &DaemonCounters::ring_full_waits},
    {"ring_depth", "fgmcald_ring_depth", "gauge", "Frames queued in the ring", "", &DaemonCounters::ring_depth},
    {"ring_high_water", "fgmcald_ring_high_water", "gauge", "Most frames ever queued in the ring", "",
     &DaemonCounters::ring_high_water},
    {"output_waits", "fgmcald_output_waits_total", "counter",
     "Publish attempts that waited for a slow subscriber (nodrop)", "", &DaemonCounters::output_waits},
    {"output_errors", "fgmcald_output_errors_total", "counter", "Frames the output socket refused (not published)", "",
     &DaemonCounters::output_errors},
    {"reloads_ok", nullptr, nullptr, nullptr, nullptr, &DaemonCounters::reloads_ok},
    {"reloads_failed", nullptr, nullptr, nullptr, nullptr, &DaemonCounters::reloads_failed},
    {"peer_disconnects", "fgmcald_input_peer_disconnects_total", "counter",
     "Input peers dropped by ZeroMQ (closed, restarted, or above ZMQ_MAXMSGSIZE)", "",
     &DaemonCounters::peer_disconnects},
    {"input_reconnects", "fgmcald_input_reconnects_total", "counter",
     "Input reconnections made after a disconnect or a failed handshake (connect mode)", "",
     &DaemonCounters::input_reconnects},
    {"input_errors", "fgmcald_input_receive_errors_total", "counter",
     "Receive calls on the input socket that failed with a ZeroMQ error (retried after 10 ms)", "",
     &DaemonCounters::input_errors},
    {"shutdown_undelivered", "fgmcald_shutdown_undelivered_total", "counter",
     "Frames accepted but not published because shutdown.timeout_s ran out", "", &DaemonCounters::shutdown_undelivered},
    {"dsl_no_phase", "fgmcald_dsl_no_phase_total", "counter",
     "Frames without a phase reference (no DSL, GSE, GSM or spin fit)", "", &DaemonCounters::dsl_no_phase},
    {"geo_outside_attitude", "fgmcald_geo_skipped_total", "counter", "Frames given no GSE/GSM, by reason",
     "reason=\"outside_attitude\"", &DaemonCounters::geo_outside_attitude},
    {"geo_no_attitude", "fgmcald_geo_skipped_total", nullptr, nullptr, "reason=\"no_attitude\"",
     &DaemonCounters::geo_no_attitude},
    {"spin_fit_overflows", "fgmcald_spin_fit_overflows_total", "counter",
     "Spins with more samples than a fitter holds (reported with npoints 0)", "", &DaemonCounters::spin_fit_overflows},
    {"attitude_reloads_ok", "fgmcald_attitude_reloads_total", "counter",
     "Attitude file reloads (the first load is not one)", "result=\"ok\"", &DaemonCounters::attitude_reloads_ok},
    {"attitude_reloads_failed", "fgmcald_attitude_reloads_total", nullptr, nullptr, "result=\"failed\"",
     &DaemonCounters::attitude_reloads_failed},
    {"attitude_version", "fgmcald_attitude_version", "gauge", "Version of the attitude file in service (0 = none)", "",
     &DaemonCounters::attitude_version},
    {"spin_model_frames", "fgmcald_spin_model_frames_total", "counter",
     "Frames whose phase and spin period came from the spin model", "", &DaemonCounters::spin_model_frames},
    {"spin_model_extrapolated", "fgmcald_spin_model_extrapolated_samples_total", "counter",
     "Samples more than 1 h outside the spin model (extrapolated as SPEDAS does)", "",
     &DaemonCounters::spin_model_extrapolated},
    {"spin_model_reloads_ok", "fgmcald_spin_model_reloads_total", "counter",
     "Spin model reloads (the first load is not one)", "result=\"ok\"", &DaemonCounters::spin_model_reloads_ok},
    {"spin_model_reloads_failed", "fgmcald_spin_model_reloads_total", nullptr, nullptr, "result=\"failed\"",
     &DaemonCounters::spin_model_reloads_failed},
    {"spin_model_version", "fgmcald_spin_model_version", "gauge", "Version of the spin model in service (0 = none)", "",
     &DaemonCounters::spin_model_version},
    {"harmonics_no_phase", "fgmcald_spin_harmonics_skipped_samples_total", "counter",
     "Samples left without the spin-harmonic removal, by reason", "reason=\"no_phase\"",
     &DaemonCounters::harmonics_no_phase},
    {"harmonics_shadow", "fgmcald_spin_harmonics_skipped_samples_total", nullptr, nullptr, "reason=\"shadow\"",
     &DaemonCounters::harmonics_shadow},
    {"harmonics_no_table", "fgmcald_spin_harmonics_skipped_samples_total", nullptr, nullptr, "reason=\"no_table\"",
     &DaemonCounters::harmonics_no_table},
    {"harmonics_reloads_ok", "fgmcald_spin_harmonics_reloads_total", "counter",
     "Spin-harmonic table reloads (the first load is not one)", "result=\"ok\"", &DaemonCounters::harmonics_reloads_ok},
    {"harmonics_reloads_failed", "fgmcald_spin_harmonics_reloads_total", nullptr, nullptr, "result=\"failed\"",
     &DaemonCounters::harmonics_reloads_failed},
    {"harmonics_version", "fgmcald_spin_harmonics_version", "gauge",
     "Version of the spin-harmonic tables in service (0 = none)", "", &DaemonCounters::harmonics_version},
    {"auth_denied", "fgmcald_auth_denied_total", "counter", "CURVE clients refused by ZAP (key not in the list)", "",
     &DaemonCounters::auth_denied},
    {"auth_list_errors", "fgmcald_auth_list_errors_total", "counter",
     "Allow-list problems: malformed lines skipped, a list missing or unreadable (the last list kept)", "",
     &DaemonCounters::auth_list_errors},
    {"auth_connections_cut", "fgmcald_auth_connections_cut_total", "counter",
     "Sockets replaced after an allow-list lost a key (every open connection of that socket cut)", "",
     &DaemonCounters::auth_connections_cut},
    {"auth_handshake_failed_input", "fgmcald_auth_handshake_failed_total", "counter",
     "Failed handshakes (refused keys, wrong server keys, plain against CURVE) by socket", "socket=\"input\"",
     &DaemonCounters::auth_handshake_failed_input},
    {"auth_handshake_failed_output", "fgmcald_auth_handshake_failed_total", nullptr, nullptr, "socket=\"output\"",
     &DaemonCounters::auth_handshake_failed_output},
};

// Per-probe counters: JSON "<probe>_<suffix>", Prometheus {probe="..."} plus `labels`.
struct ProbeRow {
  const char* json_suffix;
  const char* family;
  const char* type;
  const char* help;
  const char* labels;
  std::array<C, kNumProbes> DaemonCounters::*member;
};
constexpr ProbeRow kPerProbe[] = {
    {"frames", "fgmcald_frames_in_total", "counter", "Frames accepted into the ring", "",
     &DaemonCounters::frames_per_probe},
    {"samples", "fgmcald_samples_in_total", "counter", "Samples accepted into the ring", "",
     &DaemonCounters::samples_per_probe},
    {"frames_out", "fgmcald_frames_out_total", "counter", "Frames published", ",coordinates=\"ssl\"",
     &DaemonCounters::frames_out_per_probe},
    {"dsl_frames_out", "fgmcald_frames_out_total", nullptr, nullptr, ",coordinates=\"dsl\"",
     &DaemonCounters::dsl_frames_out_per_probe},
    {"gse_frames_out", "fgmcald_frames_out_total", nullptr, nullptr, ",coordinates=\"gse\"",
     &DaemonCounters::gse_frames_out_per_probe},
    {"gsm_frames_out", "fgmcald_frames_out_total", nullptr, nullptr, ",coordinates=\"gsm\"",
     &DaemonCounters::gsm_frames_out_per_probe},
    {"samples_out", "fgmcald_samples_out_total", "counter", "Samples published", ",coordinates=\"ssl\"",
     &DaemonCounters::samples_out_per_probe},
    {"dsl_samples_out", "fgmcald_samples_out_total", nullptr, nullptr, ",coordinates=\"dsl\"",
     &DaemonCounters::dsl_samples_out_per_probe},
    {"spin_fits_out", "fgmcald_spin_fits_out_total", "counter", "Spin fits published on fgs/<probe>", "",
     &DaemonCounters::spin_fits_out_per_probe},
    {"harmonics_corrected", "fgmcald_spin_harmonics_samples_total", "counter",
     "Samples with the spin harmonics removed", "", &DaemonCounters::harmonics_corrected},
    {"dropped_oldest", "fgmcald_dropped_total", "counter", "Frames dropped by the full-ring policy",
     ",policy=\"drop-oldest\"", &DaemonCounters::dropped_oldest_per_probe},
    {"dropped_newest", "fgmcald_dropped_total", nullptr, nullptr, ",policy=\"drop-newest\"",
     &DaemonCounters::dropped_newest_per_probe},
    {"reloads_ok", "fgmcald_cal_reloads_total", "counter", "Cal file reloads (the first load is not one)",
     ",result=\"ok\"", &DaemonCounters::reloads_ok_per_probe},
    {"reloads_failed", "fgmcald_cal_reloads_total", nullptr, nullptr, ",result=\"failed\"",
     &DaemonCounters::reloads_failed_per_probe},
    {"seq_gaps", "fgmcald_sequence_gap_frames_total", "counter",
     "Frames missing according to the source's sequence numbers", "", &DaemonCounters::seq_gaps},
    {"seq_gap_events", "fgmcald_sequence_gaps_total", "counter", "Gaps in the source's sequence numbers", "",
     &DaemonCounters::seq_gap_events},
    {"seq_resets", "fgmcald_sequence_resets_total", "counter", "Sequence numbers going backwards (source restarts)", "",
     &DaemonCounters::seq_resets},
    {"cal_version", "fgmcald_cal_version", "gauge", "Version of the cal file in service (0 = none)", "",
     &DaemonCounters::cal_version},
    {"dac_jumps", "fgmcald_dac_jumps_total", "counter", "DAC non-linearity jumps corrected (spedas profile)", "",
     &DaemonCounters::dac_jumps},
    {"dac_corrections", "fgmcald_dac_corrections_total", "counter", "Component samples given a DAC correction", "",
     &DaemonCounters::dac_corrections},
    {"bz_unavailable", "fgmcald_bz_unavailable_samples_total", "counter",
     "Probe-E samples with Bz NaN (sensor unusable since 2024-05-25)", "", &DaemonCounters::bz_unavailable},
    {"spin_tone_estimated", "fgmcald_spin_tone_estimated_samples_total", "counter",
     "Samples with the live spin-tone estimate subtracted from x, y", "", &DaemonCounters::spin_tone_estimated},
};

}  // namespace

std::string DaemonCounters::to_prometheus() const {
  std::string s;
  auto family = [&s](const char* name, const char* type, const char* help) {
    s += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
  };
  auto line = [&s](const std::string& name, const std::string& labels, uint64_t x) {
    s += name + (labels.empty() ? "" : "{" + labels + "}") + " " + std::to_string(x) + "\n";
  };
  for (const ScalarRow& r : kScalars) {
    if (!r.family) continue;
    if (r.type) family(r.family, r.type, r.help);
    line(r.family, r.labels, v(this->*r.member));
  }
  for (const ProbeRow& r : kPerProbe) {
    if (r.type) family(r.family, r.type, r.help);
    const auto& a = this->*r.member;
    for (size_t p = 0; p < kNumProbes; ++p)
      line(r.family, std::string("probe=\"") + kProbeNames[p] + "\"" + r.labels, v(a[p]));
  }
  family("fgmcald_rejected_total", "counter", "Input frames rejected, by reason");
  for (size_t i = 0; i < rejects.size(); ++i) {
    line("fgmcald_rejected_total", std::string("reason=\"") + reject_name(static_cast<Reject>(i)) + "\"",
         v(rejects[i]));
  }
  family("fgmcald_last_sample_time_seconds", "gauge", "Unix time of the newest SSL sample published (0 = none yet)");
  for (size_t p = 0; p < kNumProbes; ++p) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.6f", std::bit_cast<double>(v(last_sample_time_bits[p])));
    s += std::string("fgmcald_last_sample_time_seconds{probe=\"") + kProbeNames[p] + "\"} " + buf + "\n";
  }
  family("fgmcald_input_idle_seconds", "gauge", "Seconds since the last input message (since start if none)");
  {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.3f", input_idle_seconds());
    s += std::string("fgmcald_input_idle_seconds ") + buf + "\n";
  }
  family("fgmcald_build_info", "gauge", "Always 1; the version of this fgmcald in a label");
  line("fgmcald_build_info", "version=\"" FGMCAL_VERSION "\"", 1);
  family("fgmcald_frame_latency_seconds", "histogram", "In-daemon latency, frame received to published");
  uint64_t cum = 0;
  for (size_t i = 0; i < latency_buckets.size(); ++i) {
    cum += v(latency_buckets[i]);
    char le[32];
    if (i < kLatencyBounds.size())
      std::snprintf(le, sizeof le, "%g", kLatencyBounds[i]);
    else
      std::snprintf(le, sizeof le, "+Inf");
    s += std::string("fgmcald_frame_latency_seconds_bucket{le=\"") + le + "\"} " + std::to_string(cum) + "\n";
  }
  char sum[64];
  std::snprintf(sum, sizeof sum, "%.9f", static_cast<double>(v(latency_sum_ns)) * 1e-9);
  s += std::string("fgmcald_frame_latency_seconds_sum ") + sum + "\n";
  s += "fgmcald_frame_latency_seconds_count " + std::to_string(cum) + "\n";
  return s;
}

std::string DaemonCounters::summary_line() const {
  std::string s = "frames in/out " + std::to_string(v(frames_in)) + "/" + std::to_string(v(frames_out)) +
                  ", samples in/out " + std::to_string(v(samples_in)) + "/" + std::to_string(v(samples_out)) +
                  ", rejected " + std::to_string(rejects_total());
  std::string why;
  for (size_t i = 0; i < rejects.size(); ++i) {
    if (v(rejects[i]))
      why += std::string(why.empty() ? "" : " ") + reject_name(static_cast<Reject>(i)) + "=" +
             std::to_string(v(rejects[i]));
  }
  if (!why.empty()) s += " (" + why + ")";
  s += ", dropped oldest/newest " + std::to_string(v(dropped_oldest)) + "/" + std::to_string(v(dropped_newest));
  uint64_t gaps = 0;
  for (const auto& g : seq_gaps) gaps += v(g);
  uint64_t jumps = 0, bz = 0, tone = 0;
  for (size_t p = 0; p < kNumProbes; ++p) {
    jumps += v(dac_jumps[p]);
    bz += v(bz_unavailable[p]);
    tone += v(spin_tone_estimated[p]);
  }
  if (jumps) s += ", DAC jumps corrected " + std::to_string(jumps);
  if (bz) s += ", Bz unavailable " + std::to_string(bz);
  if (tone) s += ", spin tone estimated " + std::to_string(tone);
  s += ", seq gaps " + std::to_string(gaps) + ", reloads ok/failed " + std::to_string(v(reloads_ok)) + "/" +
       std::to_string(v(reloads_failed)) + ", ring high-water " + std::to_string(v(ring_high_water));
  return s;
}

std::string DaemonCounters::to_json() const {
  std::string s = "{";
  auto kv = [&s](const std::string& k, uint64_t x) {
    if (s.size() > 1) s += ",";
    s += "\"" + k + "\":" + std::to_string(x);
  };
  for (const ScalarRow& r : kScalars)
    if (r.json) kv(r.json, v(this->*r.member));
  kv("rejected", rejects_total());
  for (size_t i = 0; i < rejects.size(); ++i)
    kv(std::string("reject_") + reject_name(static_cast<Reject>(i)), v(rejects[i]));
  for (size_t p = 0; p < kNumProbes; ++p)
    for (const ProbeRow& r : kPerProbe) kv(std::string(kProbeNames[p]) + "_" + r.json_suffix, v((this->*r.member)[p]));
  return s + "}";
}

}  // namespace fgmcal
