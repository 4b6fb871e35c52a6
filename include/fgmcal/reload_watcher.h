// ReloadWatcher: the one mechanism by which a process keeps files in service
// and re-reads them when they change: the daemon's cal files, attitude file,
// spin-harmonic tables and spin model (one watcher, pipeline.cpp) and the
// CURVE allow-lists (the ZAP handler's own, curve_auth.h).
//
// Each entry is a file or a directory; its signature is a hash of the mtime,
// size and inode of the file, or of every file in the directory and a few
// levels below. A change is taken (the entry's `load` called) once its
// signature has stayed the same for the stability window, so a writer is
// not caught half-way and a passing state (the empty file `echo KEY > list`
// leaves for a moment) is never taken; never on the poll that first sees it,
// except a file replaced by a rename (a new inode where there was a file:
// complete by construction), taken on the poll that sees it.
// A deleted file is a change too (its load reports the error). What to do
// with the text is the owner's: `load` parses and puts the new version in
// service (a Registry, registry.h) or returns the error, the version in
// service staying; `report` counts and logs.
//
// One thread per watcher. inotify on each entry's directory wakes it at once;
// the stat poll decides. It polls every poll_ms / 2 while a change is
// pending, every poll_ms while a directory entry is watched (inotify does not
// see below its top level) or inotify is unavailable, else once a second as
// a safety net (file systems where inotify sees nothing).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fgmcal/status.h"

namespace fgmcal {

class ReloadWatcher {
 public:
  // Returns a description of the version put in service (for the log), or the error.
  using Load = std::function<Result<std::string>()>;
  // (ok, the first load, the message): the owner counts and logs.
  using Report = std::function<void(bool, bool, const std::string&)>;
  // REQUIRES: poll_ms > 0; stable_ms >= 0.
  ReloadWatcher(int poll_ms, std::chrono::milliseconds stable);
  ~ReloadWatcher();
  ReloadWatcher(const ReloadWatcher&) = delete;
  ReloadWatcher& operator=(const ReloadWatcher&) = delete;

  // Watches `path`. With `load_now`, loads it now (no stability wait;
  // reported as the first load) and returns whether that load succeeded;
  // without, the version in service is the owner's and true is returned.
  // REQUIRES: before start().
  bool add(std::string path, Load load, Report report, bool load_now = true);
  // Starts / stops the thread (stop also at destruction; idempotent).
  void start();
  void stop();
  // One poll step (what the thread runs). Any thread, also while started
  // (the ZAP handler's before a handshake, so a list replaced by a rename
  // judges it); the loads then run on the caller's thread.
  void poll_once();

 private:
  struct Entry {
    std::string path;
    Load load;
    Report report;
    uint64_t handled = 0;  // signature last acted on
    uint64_t pending = 0;  // signature seen by the previous poll
    uint64_t inode = 0;    // of the regular file at `handled` (0: none, or a directory)
    std::chrono::steady_clock::time_point pending_since;
  };
  void run();
  bool any_pending() const;
  void take(Entry& e, uint64_t sig, uint64_t inode);

  const int poll_ms_;
  const std::chrono::milliseconds stable_;
  // Fixed by add() before start(); each entry's state guarded by poll_mu_.
  std::mutex poll_mu_;
  std::vector<Entry> entries_;
  bool deep_ = false;  // a directory entry: poll at poll_ms even with inotify
  std::atomic<bool> stop_{false};
  std::thread thread_;
  int inotify_fd_ = -1;
  int wake_fd_ = -1;  // eventfd: stop() wakes the thread at once
};

}  // namespace fgmcal
