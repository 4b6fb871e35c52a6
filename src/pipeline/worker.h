// Worker: fgmcald's calibration thread. Ring slot -> (DAC state, cached
// Mcal/Ocal/Mfilter, SIMD kernel: FrameCalibrator) -> SslFrame -> PUB socket,
// optionally with its products (worker_products.cpp: DSL, GSE, GSM, spin
// fits). Shares with the receiver only the Handoff
// (details/handoff.h); reads cal snapshots from the CalRegistry.
// Idle, it sleeps on the frame_ready doorbell and wakes once a second to
// advance its heartbeat, so /healthz and the watchdog tell a wedged worker
// (heartbeat stalled) from an idle one.
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <limits>
#include <memory>
#include <vector>
#include <zmq.hpp>

#include "cal_registry.h"
#include "details/handoff.h"
#include "details/products_in_service.h"
#include "details/rate_limited_log.h"
#include "details/revocation.h"
#include "fgm.pb.h"
#include "fgmcal/daemon_config.h"
#include "fgmcal/daemon_counters.h"
#include "fgmcal/frame_calibrator.h"
#include "fgmcal/frame_products.h"

namespace fgmcal::details {

class Worker {
 public:
  Worker(const DaemonConfig& cfg, DaemonCounters& counters, Handoff& handoff, const CalRegistry& registry,
         const AttitudeRegistry& attitude, const HarmonicsRegistry& harmonics, const SpinModelRegistry& spin_models,
         const DacTable& dac_table, std::shared_ptr<spdlog::logger> log);

  // REQUIRES: before run().
  void attach(zmq::socket_t pub, zmq::socket_t monitor = {}) {
    pub_ = std::move(pub);
    monitor_ = std::move(monitor);
  }
  // REQUIRES: before run(). When `generation` advances (the output's
  // allow-list lost a key), the socket is replaced by remake(): every open
  // connection is cut, the subscribers reconnect and the removed key is refused.
  using Remake = RemakeSockets;
  void on_revocation(const std::atomic<uint64_t>* generation, Remake remake) {
    revocations_ = generation;
    seen_revocations_ = generation->load(std::memory_order_acquire);
    remake_ = std::move(remake);
  }
  // The thread body: returns once handoff.input_done is set and the ring is
  // empty (every accepted frame published).
  void run();
  // Any thread: after this steady-clock time the worker stops waiting for
  // slow subscribers; frames it cannot publish are counted shutdown_undelivered.
  void set_deadline(Clock::time_point t) {
    deadline_ns_.store(t.time_since_epoch().count(), std::memory_order_release);
  }
  // After run() returned: closes the socket; linger (flushing queued frames)
  // is cut to what is left before the deadline.
  void close();

 private:
  // The next slot, sleeping while there is none; nullptr once input is done and drained.
  FrameSlot* next_slot();
  void pop();
  void publish(FrameSlot& s, const CalSnapshot& cal);
  void publish_null(const FrameSlot& s);
  // The products of the SSL frame in out_ (worker_products.cpp).
  void publish_products(const FrameSlot& s, const FramePhases& phases);
  void publish_geo(const FrameSlot& s);
  void publish_spin_fits(const FrameSlot& s, const FramePhases& phases);
  // Publishes a spin-fit message on fgs/<probe>.
  void send_fit(const FrameSlot& s, themis::fgm::v1::SpinFit& fit);
  // Returns false iff the frame was not sent: an output error, the shutdown
  // deadline, or (drop-oldest) the receiver asking for room while this, the
  // oldest frame in the ring, waits for a slow subscriber. `count`: the SSL
  // frame's counters (a product's are its caller's).
  bool send(const FrameSlot& s, const char* topic, google::protobuf::MessageLite& out, bool count);
  void check_revocation();
  void drain_monitor();

  bool past_deadline() const {
    return Clock::now().time_since_epoch().count() >= deadline_ns_.load(std::memory_order_acquire);
  }

  // Any thread.
  std::atomic<Clock::rep> deadline_ns_{std::numeric_limits<Clock::rep>::max()};

  // Set at construction; read-only after.
  const DaemonConfig& cfg_;
  DaemonCounters& counters_;
  Handoff& handoff_;
  const CalRegistry& registry_;
  const AttitudeRegistry& attitude_reg_;
  const HarmonicsRegistry& harmonics_reg_;
  const SpinModelRegistry& spin_model_reg_;

  // The worker thread only.
  zmq::socket_t pub_;
  const std::atomic<uint64_t>* revocations_ = nullptr;
  uint64_t seen_revocations_ = 0;
  Remake remake_;
  zmq::socket_t monitor_;  // PAIR: handshake failures on pub_
  Clock::time_point next_monitor_drain_{};
  FrameCalibrator calibrator_;
  RateLimitedLog limited_;
  std::array<std::shared_ptr<const CalSnapshot>, kNumProbes> snaps_{};
  uint64_t seen_generation_ = ~uint64_t{0};
  themis::fgm::v1::SslFrame out_, dsl_out_, gse_out_, gsm_out_;
  themis::fgm::v1::SpinFit fit_out_;
  std::array<std::string, kNumProbes> dsl_topics_, gse_topics_, gsm_topics_, fgs_topics_;
  std::shared_ptr<const Attitude> attitude_;  // refreshed when attitude_reg_'s generation moves
  uint64_t seen_attitude_generation_ = 0;
  std::array<GeoInterpolator, kNumProbes> geo_{};  // each probe's piece of the geometry (coordinates.h)
  std::shared_ptr<HarmonicsInService> harmonics_;  // in calibrator_; refreshed when harmonics_reg_'s moves
  uint64_t seen_harmonics_generation_ = 0;
  void refresh_harmonics();
  std::shared_ptr<const SpinModels> spin_models_;  // in calibrator_; refreshed when spin_model_reg_'s moves
  uint64_t seen_spin_model_generation_ = 0;
  void refresh_spin_models();
  void count_harmonics(const FrameSlot& s, const FrameCalibrator::Report& rep);
  std::vector<std::unique_ptr<SpinFitter>> fitters_;  // [probe * 3 + type], with output.spin_fits
};

}  // namespace fgmcal::details
