// Liveness: what /healthz and the systemd watchdog ask of a running fgmcald.
// - worker_alive(): the worker's heartbeat advanced since the previous check,
//   or the previous change is less than 2 s old. The worker beats at every
//   frame, every output wait and at least once a second when idle, so only a
//   wedged worker stands still (the watchdog's question: a restart helps).
// - healthy(): worker_alive() and, with input.max_silence_s > 0, an input
//   message within that many seconds (/healthz's question; the watchdog does
//   not ask it, since a restart would not bring a quiet upstream back).
// Thread-safety: both from any thread (the metrics thread and main).
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

#include "fgmcal/daemon_counters.h"

namespace fgmcal {

class Liveness {
 public:
  Liveness(const DaemonCounters& counters, double max_silence_s) : counters_(counters), max_silence_s_(max_silence_s) {}

  bool worker_alive(std::string* why) {
    std::lock_guard<std::mutex> lock(mu_);
    const uint64_t beat = counters_.worker_heartbeat.load(std::memory_order_relaxed);
    const auto now = std::chrono::steady_clock::now();
    if (beat != last_beat_) {
      last_beat_ = beat;
      last_change_ = now;
      return true;
    }
    if (now - last_change_ < std::chrono::seconds(2)) return true;
    if (why) *why = "worker thread has not advanced for 2 s";
    return false;
  }

  bool healthy(std::string* why) { return worker_alive(why) && input_fresh(why); }

 private:
  bool input_fresh(std::string* why) const {
    if (!(max_silence_s_ > 0)) return true;
    const double idle = counters_.input_idle_seconds();
    if (idle <= max_silence_s_) return true;
    if (why) {
      *why = "no input for " + std::to_string(static_cast<long long>(idle)) +
             " s (input.max_silence_s = " + std::to_string(max_silence_s_) + ")";
    }
    return false;
  }

  // Set at construction; read-only after.
  const DaemonCounters& counters_;
  const double max_silence_s_;

  std::mutex mu_;
  uint64_t last_beat_ = 0;                                                                // guarded by mu_
  std::chrono::steady_clock::time_point last_change_ = std::chrono::steady_clock::now();  // guarded by mu_
};

}  // namespace fgmcal
