// AttitudeWatcher: the spin-axis attitude file (attitude.file) in service,
// hot-reloaded as the cal files are (cal_registry.h): a change is taken once
// the file's (mtime, size, inode) has been stable for a poll period; a file
// that fails to parse, is deleted or unreadable leaves the previous version
// in service, logged (file:line and reason) and counted.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "cal_registry.h"
#include "fgmcal/coordinates.h"
#include "fgmcal/daemon_counters.h"

namespace fgmcal {

// Thread-safety: get() and set() from any thread; readers poll generation()
// (one acquire load per frame) and take the mutex only when it changed.
class AttitudeRegistry {
 public:
  uint64_t generation() const { return generation_.load(std::memory_order_acquire); }
  std::shared_ptr<const Attitude> get() const;
  void set(std::shared_ptr<const Attitude> a);

 private:
  mutable std::mutex mu_;
  std::shared_ptr<const Attitude> att_;
  std::atomic<uint64_t> generation_{0};
};

class AttitudeWatcher {
 public:
  AttitudeWatcher(std::string path, int poll_ms, AttitudeRegistry& reg, DaemonCounters& counters, CalLogFn log);
  ~AttitudeWatcher();
  // Loads the file now. Returns false iff it could not be loaded (logged, counted).
  bool initial_load();
  void start();
  void stop();
  // One poll step (the thread's); exposed for tests.
  void poll_once();

 private:
  struct Sig {
    bool exists = false;
    int64_t mtime_ns = 0, size = -1;
    uint64_t ino = 0;
    bool operator==(const Sig&) const = default;
  };
  Sig stat_file() const;
  void try_load(const Sig& sig);

  const std::string path_;
  const int poll_ms_;
  AttitudeRegistry& reg_;
  DaemonCounters& counters_;
  CalLogFn log_;
  // The watcher thread only (and initial_load before start).
  Sig handled_, pending_;
  uint64_t version_ = 0;
  // Guarded by mu_: the stop request.
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace fgmcal
