#include "fgmcal/daemon_counters.h"

#include <string>

namespace fgmcal {

int probe_index(const std::string& name) {
  for (size_t i = 0; i < kNumProbes; ++i)
    if (name == kProbeNames[i]) return static_cast<int>(i);
  return -1;
}

const char* reject_name(Reject r) {
  switch (r) {
    case Reject::kMalformed: return "malformed";
    case Reject::kTooManyParts: return "too_many_parts";
    case Reject::kUnknownProbe: return "unknown_probe";
    case Reject::kNoCal: return "no_cal";
    case Reject::kLengthMismatch: return "length_mismatch";
    case Reject::kEmpty: return "empty";
    case Reject::kBadTime: return "bad_time";
    case Reject::kBadRate: return "bad_rate";
    case Reject::kBadHeader: return "bad_header";
    case Reject::kBadField: return "bad_field";
    case Reject::kOversized: return "oversized";
    case Reject::kCount: break;
  }
  return "?";
}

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
uint64_t v(const std::atomic<uint64_t>& a) { return a.load(std::memory_order_relaxed); }
}  // namespace

std::string DaemonCounters::summary_line() const {
  std::string s = "frames in/out " + std::to_string(v(frames_in)) + "/" + std::to_string(v(frames_out)) +
                  ", samples in/out " + std::to_string(v(samples_in)) + "/" + std::to_string(v(samples_out)) +
                  ", rejected " + std::to_string(rejects_total());
  std::string why;
  for (size_t i = 0; i < rejects.size(); ++i) {
    if (v(rejects[i])) why += std::string(why.empty() ? "" : " ") + reject_name(static_cast<Reject>(i)) + "=" +
                              std::to_string(v(rejects[i]));
  }
  if (!why.empty()) s += " (" + why + ")";
  s += ", dropped oldest/newest " + std::to_string(v(dropped_oldest)) + "/" + std::to_string(v(dropped_newest));
  uint64_t gaps = 0;
  for (const auto& g : seq_gaps) gaps += v(g);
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
  kv("messages_in", v(messages_in));
  kv("frames_in", v(frames_in));
  kv("samples_in", v(samples_in));
  kv("bytes_in", v(bytes_in));
  kv("frames_out", v(frames_out));
  kv("samples_out", v(samples_out));
  kv("rejected", rejects_total());
  for (size_t i = 0; i < rejects.size(); ++i) kv(std::string("reject_") + reject_name(static_cast<Reject>(i)), v(rejects[i]));
  kv("dropped_oldest", v(dropped_oldest));
  kv("dropped_newest", v(dropped_newest));
  kv("ring_full_waits", v(ring_full_waits));
  kv("output_waits", v(output_waits));
  kv("output_errors", v(output_errors));
  kv("ring_high_water", v(ring_high_water));
  kv("reloads_ok", v(reloads_ok));
  kv("reloads_failed", v(reloads_failed));
  kv("peer_disconnects", v(peer_disconnects));
  kv("dsl_frames_out", v(dsl_frames_out));
  kv("dsl_no_phase", v(dsl_no_phase));
  for (size_t p = 0; p < kNumProbes; ++p) {
    const std::string n = kProbeNames[p];
    kv(n + "_frames", v(frames_per_probe[p]));
    kv(n + "_seq_gaps", v(seq_gaps[p]));
    kv(n + "_seq_gap_events", v(seq_gap_events[p]));
    kv(n + "_seq_resets", v(seq_resets[p]));
    kv(n + "_cal_version", v(cal_version[p]));
  }
  return s + "}";
}

}  // namespace fgmcal
