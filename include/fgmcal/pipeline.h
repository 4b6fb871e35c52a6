// Pipeline: fgmcald's threads. Receiver (SUB -> decode -> validate -> ring
// slot), worker (ring -> Calibrator -> SslFrame -> PUB) and the cal watcher.
//
// Nothing is allocated per frame by this code in steady state: ring slots,
// the decode message, the output message and the encode buffer are sized at
// start-up and reused (libzmq still allocates its own message buffers).
// Thread-safety: start/request_stop/wait from one controlling thread;
// counters() may be read from any thread.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "fgmcal/daemon_config.h"
#include "fgmcal/daemon_counters.h"
#include "fgmcal/status.h"

namespace fgmcal {

class Pipeline {
 public:
  explicit Pipeline(DaemonConfig cfg);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // Binds/connects the sockets, loads the cal files and starts the threads.
  // Returns an error naming the endpoint or directory on failure.
  Status start();
  // Stop receiving at once; the worker publishes what the ring holds, for at
  // most shutdown_timeout_s (then counts the rest shutdown_undelivered), and
  // the threads exit. Safe to call from a signal-handling thread.
  void request_stop();
  // Joins the threads (after request_stop).
  void wait();

  const DaemonCounters& counters() const { return counters_; }
  const DaemonConfig& config() const { return cfg_; }
  size_t cal_files_loaded() const { return cal_loaded_; }

 private:
  struct Impl;
  DaemonConfig cfg_;
  DaemonCounters counters_;
  std::unique_ptr<Impl> impl_;
  size_t cal_loaded_ = 0;
};

}  // namespace fgmcal
