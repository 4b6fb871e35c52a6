// ReloadWatcher: a file (or a directory of files) the daemon keeps in service
// and re-reads when it changes, as the cal files are (cal_registry.h): a
// change is taken once its signature (a hash of the mtime, size, inode of the
// file, or of every file in the directory and below) has stayed the same for one poll
// period, so a slow writer is not caught half-way. What to do with the text is
// the owner's: `load` parses and puts the new version in service (or returns
// the error, the previous version staying), `report` counts and logs.
// Registry<T>: the version in service, handed from the watcher to the worker.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "fgmcal/status.h"

namespace fgmcal::details {

// Thread-safety: set() and get() from any thread; readers poll generation()
// (one acquire load per frame) and take the mutex only when it changed.
template <typename T>
class Registry {
 public:
  uint64_t generation() const { return generation_.load(std::memory_order_acquire); }
  std::shared_ptr<T> get() const {
    std::lock_guard<std::mutex> lock(mu_);
    return value_;
  }
  void set(std::shared_ptr<T> v) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      value_ = std::move(v);
    }
    // release: a reader that sees the new generation also sees the new pointer.
    generation_.fetch_add(1, std::memory_order_release);
  }

 private:
  mutable std::mutex mu_;
  std::shared_ptr<T> value_;
  std::atomic<uint64_t> generation_{0};
};

class ReloadWatcher {
 public:
  // Returns a description of the version put in service (for the log), or the error.
  using Load = std::function<Result<std::string>()>;
  // (ok, the first load, the message): the owner counts and logs.
  using Report = std::function<void(bool, bool, const std::string&)>;
  ReloadWatcher(std::string path, int poll_ms, Load load, Report report);
  ~ReloadWatcher();
  // Loads now. Returns false iff nothing could be put in service.
  bool initial_load();
  void start();
  void stop();
  // One poll step (the thread's); exposed for tests.
  void poll_once();

 private:
  uint64_t signature() const;
  void try_load(bool initial);

  const std::string path_;
  const int poll_ms_;
  Load load_;
  Report report_;
  // The watcher thread only (and initial_load before start).
  uint64_t handled_ = 0, pending_ = 0;
  // Guarded by mu_: the stop request.
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace fgmcal::details
