// CalRegistry and CalWatcher: the cal files in service, hot-reloaded.
//
// The watcher thread polls the cal directory (inotify wakes it early where
// available), parses a changed file OFF the hot path and swaps the new
// version in atomically. A file that fails to parse, is empty, lacks its final
// newline (still being written) or is deleted leaves the previous version in
// service; the failure is logged once per change and counted. A change is
// taken once the file's (mtime, size, inode) has been unchanged for
// `stable_ms`, so a slow writer is not caught half-way (writers that replace
// the file by rename are never seen half-way at all).
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "fgmcal/cal_file.h"
#include "fgmcal/daemon_counters.h"
#include "fgmcal/frame_calibrator.h"

namespace fgmcal {

// Thread-safety: set() and get() from any thread. Readers poll generation()
// (one acquire load) per frame and take the mutex only when it changed.
class CalRegistry {
 public:
  uint64_t generation() const { return generation_.load(std::memory_order_acquire); }
  std::shared_ptr<const CalSnapshot> get(size_t probe) const;
  void set(size_t probe, std::shared_ptr<const CalSnapshot> snap);

 private:
  mutable std::mutex mu_;
  std::array<std::shared_ptr<const CalSnapshot>, kNumProbes> snaps_{};
  std::atomic<uint64_t> generation_{0};
};

// Log sink: (is_error, message). Keeps this unit free of a logging library.
using CalLogFn = std::function<void(bool, const std::string&)>;

class CalWatcher {
 public:
  // stable_ms < 0 means poll_ms; 0 means "unchanged since the previous poll".
  CalWatcher(std::string dir, int poll_ms, CalRegistry& reg, DaemonCounters& counters, CalLogFn log,
             int stable_ms = -1);
  ~CalWatcher();

  // Loads every present file immediately (no stability wait). Returns the
  // number of probes with a cal file in service.
  size_t initial_load();
  // Starts / stops the watcher thread.
  void start();
  void stop();
  // One poll step (what the thread runs every poll_ms); exposed for tests.
  void poll_once();
  // The mission's token rule for 16-token lines (CalParseOptions); set before initial_load().
  void set_bz_drift_probe_e_only(bool v) { bz_drift_probe_e_only_ = v; }

 private:
  struct Sig {
    bool exists = false;
    int64_t mtime_ns = 0;
    int64_t size = -1;
    uint64_t ino = 0;
    bool operator==(const Sig& o) const {
      return exists == o.exists && mtime_ns == o.mtime_ns && size == o.size && ino == o.ino;
    }
  };
  Sig stat_file(size_t probe) const;
  void try_load(size_t probe, const Sig& sig);
  void run();

  std::string dir_;
  std::array<std::string, kNumProbes> paths_;  // built once: polling allocates nothing
  int poll_ms_;
  CalRegistry& reg_;
  DaemonCounters& counters_;
  CalLogFn log_;
  std::array<Sig, kNumProbes> handled_{};  // signature last acted on
  std::array<Sig, kNumProbes> pending_{};  // signature seen on the previous poll
  std::array<std::chrono::steady_clock::time_point, kNumProbes> pending_since_{};
  int stable_ms_;
  std::array<uint64_t, kNumProbes> version_{};
  std::atomic<bool> stop_{false};
  std::thread thread_;
  int inotify_fd_ = -1;
  int wake_fd_ = -1;  // eventfd: stop() wakes the thread at once
  bool bz_drift_probe_e_only_ = false;
};

}  // namespace fgmcal
