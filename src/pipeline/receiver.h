// Receiver: fgmcald's input thread. SUB socket (and its monitor) -> accept
// the frame (accept_frame: the one place a frame is accepted or counted
// rejected) -> sequence bookkeeping -> a ring slot for the worker.
// Shares with the worker only the Handoff (details/handoff.h: the ring, the
// doorbells and the stop/drain protocol).
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string_view>
#include <zmq.hpp>

#include "details/handoff.h"
#include "details/rate_limited_log.h"
#include "details/revocation.h"
#include "fgm.pb.h"
#include "fgmcal/daemon_config.h"
#include "fgmcal/daemon_counters.h"
#include "fgmcal/raw_frame_check.h"
#include "fgmcal/sequence_tracker.h"

namespace fgmcal::details {

class Receiver {
 public:
  Receiver(const DaemonConfig& cfg, DaemonCounters& counters, Handoff& handoff, std::shared_ptr<spdlog::logger> log);

  // REQUIRES: before run(); `monitor` may be empty (no disconnect events).
  void attach(zmq::socket_t sub, zmq::socket_t monitor);
  using Remake = RemakeSockets;
  // REQUIRES: before run(). When `generation` advances (a bound CURVE
  // input's allow-list lost a key), the socket and its monitor are replaced
  // by remake(): a revoked publisher's open connection is cut.
  void on_revocation(const std::atomic<uint64_t>* generation, Remake remake) {
    revocations_ = generation;
    seen_revocations_ = generation->load(std::memory_order_acquire);
    remake_ = std::move(remake);
  }
  // The thread body: returns after request_stop() (reading nothing more from
  // the socket), having set handoff.input_done.
  void run();
  // Any thread.
  void request_stop() { stop_.store(true, std::memory_order_release); }
  // After run() returned: closes the sockets (the monitor is detached first).
  void close();

 private:
  void drain_monitor();
  // Connect mode: a fresh connection after the peer's session ended.
  void reconnect();
  void check_revocation();
  // Counts r and warns (rate-limited) with detail, then " in " in_dir if given.
  void reject(Reject r, std::string_view detail, std::string_view in_dir = {});
  // The ring slot to fill under the overflow policy, or nullptr (drop-newest, counted).
  FrameSlot* acquire_slot(size_t probe);
  // Counts gaps and restarts; returns true iff the source restarted.
  bool note_sequence(size_t probe, uint64_t seq);

  // Set at construction; read-only after.
  const DaemonConfig& cfg_;
  DaemonCounters& counters_;  // atomics: written here, read by the stats reporter
  Handoff& handoff_;

  // Any thread.
  std::atomic<bool> stop_{false};

  // The receiver thread only.
  zmq::socket_t sub_;
  zmq::socket_t monitor_;  // PAIR: libzmq's events for sub_
  const std::atomic<uint64_t>* revocations_ = nullptr;
  uint64_t seen_revocations_ = 0;
  Remake remake_;
  RateLimitedLog limited_;
  SequenceTracker sequences_;
  std::array<bool, kNumProbes> pending_reset_{};    // a restart seen on a frame dropped by drop-newest
  themis::fgm::v1::RawFrame raw_;                   // the full parser's buffer (frames not read in place), reused
  RawFrameView view_;                               // the frame being accepted: into the message or raw_
  std::optional<Clock::time_point> reconnect_due_;  // connect mode: when to reconnect ourselves
};

}  // namespace fgmcal::details
