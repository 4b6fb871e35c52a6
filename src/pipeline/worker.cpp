#include "worker.h"

#include <cmath>
#include <thread>

#include "fgmcal/zmq_transport.h"

namespace fgmcal::details {

namespace pb = themis::fgm::v1;

Worker::Worker(const DaemonConfig& cfg, DaemonCounters& counters, Handoff& handoff, const CalRegistry& registry,
               const AttitudeRegistry& attitude, const HarmonicsRegistry& harmonics,
               const SpinModelRegistry& spin_models, const DacTable& dac_table, std::shared_ptr<spdlog::logger> log)
    : cfg_(cfg),
      counters_(counters),
      handoff_(handoff),
      registry_(registry),
      attitude_reg_(attitude),
      harmonics_reg_(harmonics),
      spin_model_reg_(spin_models),
      calibrator_(cfg.cal, dac_table),
      limited_(std::move(log)) {
  out_.mutable_bx()->Reserve(static_cast<int>(cfg.max_samples));
  out_.mutable_by()->Reserve(static_cast<int>(cfg.max_samples));
  out_.mutable_bz()->Reserve(static_cast<int>(cfg.max_samples));
  for (size_t p = 0; p < kNumProbes; ++p) {
    dsl_topics_[p] = std::string("dsl/") + kProbeNames[p];
    gse_topics_[p] = std::string("gse/") + kProbeNames[p];
    gsm_topics_[p] = std::string("gsm/") + kProbeNames[p];
    fgs_topics_[p] = std::string("fgs/") + kProbeNames[p];
  }
  // The products' frames take their size once, here: none allocates per frame.
  for (auto* f : {&dsl_out_, &gse_out_, &gsm_out_}) {
    f->mutable_bx()->Reserve(static_cast<int>(cfg.max_samples));
    f->mutable_by()->Reserve(static_cast<int>(cfg.max_samples));
    f->mutable_bz()->Reserve(static_cast<int>(cfg.max_samples));
  }
  if (!cfg.spin_model_file.empty()) calibrator_.reserve_spin_model_samples(cfg.max_samples);
  fit_out_.mutable_gse()->Reserve(3);
  fit_out_.mutable_gsm()->Reserve(3);
  if (cfg.output_spin_fits)
    for (size_t k = 0; k < kNumProbes * 3; ++k) fitters_.push_back(std::make_unique<SpinFitter>());
}

void Worker::check_revocation() {
  if (!revocations_) return;
  const uint64_t g = revocations_->load(std::memory_order_acquire);
  if (g == seen_revocations_) return;
  SocketPair sockets(std::move(pub_), std::move(monitor_));
  const Status st = remake_sockets(sockets, remake_, nullptr);
  pub_ = std::move(sockets.first);
  monitor_ = std::move(sockets.second);
  if (!st.is_ok()) {  // tried again at the next turn; meanwhile sends fail and are counted
    limited_.warn(RateLimitedLog::kKeyRebindFailed,
                  [&] { return "output: cannot rebind after a revocation: " + st.message(); });
    return;
  }
  seen_revocations_ = g;
  counters_.auth_connections_cut.fetch_add(1, std::memory_order_relaxed);
  limited_.warn(RateLimitedLog::kKeyRevocation,
                [] { return "output: a key was revoked: open connections cut, socket rebound"; });
}

void Worker::drain_monitor() {
  // At most every 100 ms: a non-blocking read per frame would cost ~1% at small frames.
  const auto now = Clock::now();
  if (now < next_monitor_drain_) return;
  next_monitor_drain_ = now + std::chrono::milliseconds(100);
  while (auto e = transport::next_monitor_event(monitor_)) {
    std::string why;
    if (!transport::handshake_failure(*e, &why)) continue;
    counters_.auth_handshake_failed_output.fetch_add(1, std::memory_order_relaxed);
    limited_.warn(RateLimitedLog::kKeyHandshake,
                  [&] { return "output handshake with " + e->address + " failed: " + why; });
  }
}

FrameSlot* Worker::next_slot() {
  while (true) {
    counters_.worker_heartbeat.fetch_add(1, std::memory_order_relaxed);
    check_revocation();
    drain_monitor();
    if (FrameSlot* s = handoff_.ring.front()) return s;
    // A short spin catches a frame already on its way (a futex round trip is ~20 us here).
    for (int i = 0; i < 64; ++i) {
      if (FrameSlot* s = handoff_.ring.front()) return s;
#if defined(__x86_64__)
      __builtin_ia32_pause();
#endif
    }
    if (handoff_.input_done.load(std::memory_order_acquire) && !handoff_.ring.front()) return nullptr;
    const uint32_t seen = handoff_.frame_ready.arm();
    if (!handoff_.ring.front() && !handoff_.input_done.load(std::memory_order_acquire) &&
        handoff_.drop_oldest_requests.load(std::memory_order_acquire) == 0) {
      handoff_.frame_ready.wait(seen, std::chrono::seconds(1));
    }
    handoff_.frame_ready.disarm();
  }
}

void Worker::pop() {
  handoff_.ring.pop();
  handoff_.space_free.ring();
  counters_.ring_depth.store(handoff_.ring.size_approx(), std::memory_order_relaxed);
}

void Worker::run() {
  while (FrameSlot* s = next_slot()) {
    if (past_deadline()) {  // shutdown ran out of time: count what the ring still holds
      counters_.shutdown_undelivered.fetch_add(1, std::memory_order_relaxed);
      pop();
      continue;
    }
    if (handoff_.drop_oldest_requests.load(std::memory_order_acquire) > 0) {
      handoff_.drop_oldest_requests.fetch_sub(1, std::memory_order_acq_rel);
      counters_.dropped_oldest.fetch_add(1, std::memory_order_relaxed);
      counters_.dropped_oldest_per_probe[s->probe].fetch_add(1, std::memory_order_relaxed);
      // A restart on a dropped frame still restarts the probe's DAC series.
      if (s->sequence_reset) calibrator_.reset_probe(s->probe);
      pop();
      continue;
    }
    // One acquire load per frame; snapshots refresh only after a reload, and
    // a frame is calibrated entirely with the snapshot taken here.
    const uint64_t gen = registry_.generation();
    if (gen != seen_generation_) {
      const auto files = registry_.get();
      for (size_t p = 0; p < kNumProbes; ++p) snaps_[p] = files ? files->probe[p] : nullptr;
      seen_generation_ = gen;
    }
    if (cfg_.null_forwarder) {
      publish_null(*s);
      pop();
      continue;
    }
    if (s->sequence_reset) calibrator_.reset_probe(s->probe);
    const CalSnapshot* cal = snaps_[s->probe].get();
    if (cal) {
      publish(*s, *cal);
    } else {
      // Cannot happen: the receiver accepts a frame only once the probe's cal
      // version is published, which is after the registry holds it.
      counters_.output_errors.fetch_add(1, std::memory_order_relaxed);
    }
    pop();
  }
}

// The benchmark baseline: identical path minus record lookup and kernel.
void Worker::publish_null(const FrameSlot& s) {
  const int n = static_cast<int>(s.n);
  out_.mutable_bx()->Resize(n, 0.0);
  out_.mutable_by()->Resize(n, 0.0);
  out_.mutable_bz()->Resize(n, 0.0);
  double* x = out_.mutable_bx()->mutable_data();
  double* y = out_.mutable_by()->mutable_data();
  double* z = out_.mutable_bz()->mutable_data();
  for (size_t i = 0; i < s.n; ++i) {
    x[i] = s.b1[i];
    y[i] = s.b2[i];
    z[i] = s.b3[i];
  }
  out_.set_probe(kProbeNames[s.probe]);
  out_.set_datatype(static_cast<pb::DataType>(s.params.type));
  out_.set_sequence(s.sequence);
  out_.set_start_time(s.start_time);
  out_.set_sample_rate(s.params.rate_hz);
  (void)send(s, kProbeNames[s.probe], out_, true);
}

void Worker::close() {
  if (!pub_) return;  // closed already (Pipeline::wait and the destructor both close)
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                        Clock::time_point(Clock::duration(deadline_ns_.load(std::memory_order_acquire))) - Clock::now())
                        .count();
  if (left < cfg_.output_linger_ms) pub_.set(zmq::sockopt::linger, static_cast<int>(std::max<int64_t>(0, left)));
  transport::stop_monitor(pub_, monitor_);
  pub_.close();
}

bool Worker::send(const FrameSlot& s, const char* topic, google::protobuf::MessageLite& out, bool count) {
  // Encoded straight into the message ZeroMQ sends (zmq_msg_init_size: the
  // one allocation libzmq makes per message anyway), so the frame is not
  // copied again on its way out. The bytes are the encoder's, as before.
  const size_t size = out.ByteSizeLong();
  zmq::message_t msg(size);
  out.SerializeWithCachedSizesToArray(static_cast<uint8_t*>(msg.data()));
  while (true) {
    const auto st = transport::send_two_part(pub_, topic, msg);
    if (st == transport::SendStatus::kSent) break;
    if (st == transport::SendStatus::kError) {
      counters_.output_errors.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    // nodrop and a slow subscriber at its HWM: wait (this is the back-pressure),
    // but not past the shutdown deadline.
    if (past_deadline()) {
      if (count) counters_.shutdown_undelivered.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    // drop-oldest keeps the input live even when the output is stalled: the
    // receiver found the ring full and asked for room, and this frame, still
    // in its slot, is the oldest. Without this the receiver would wait on a
    // worker that waits on the subscriber, which is what `block` does.
    if (handoff_.drop_oldest_requests.load(std::memory_order_acquire) > 0) {
      handoff_.drop_oldest_requests.fetch_sub(1, std::memory_order_acq_rel);
      if (count) {
        counters_.dropped_oldest.fetch_add(1, std::memory_order_relaxed);
        counters_.dropped_oldest_per_probe[s.probe].fetch_add(1, std::memory_order_relaxed);
      }
      return false;
    }
    counters_.output_waits.fetch_add(1, std::memory_order_relaxed);
    // Waiting on a slow subscriber is not being wedged: the heartbeat goes on,
    // so /healthz and the systemd watchdog do not restart the daemon (and lose
    // its ring) over a subscriber it cannot fix; output_waits shows the wait.
    counters_.worker_heartbeat.fetch_add(1, std::memory_order_relaxed);
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  if (count) {
    counters_.frames_out.fetch_add(1, std::memory_order_relaxed);
    counters_.samples_out.fetch_add(s.n, std::memory_order_relaxed);
    counters_.frames_out_per_probe[s.probe].fetch_add(1, std::memory_order_relaxed);
    counters_.samples_out_per_probe[s.probe].fetch_add(s.n, std::memory_order_relaxed);
    counters_.observe_latency(std::chrono::duration<double>(Clock::now() - s.received).count());
    if (s.n > 0 && s.params.rate_hz > 0)
      counters_.note_last_sample_time(s.probe, s.start_time + static_cast<double>(s.n - 1) / s.params.rate_hz);
  }
  return true;
}

void Worker::publish(FrameSlot& s, const CalSnapshot& cal) {
  refresh_harmonics();
  refresh_spin_models();
  // The slot is the worker's until pop(): the DAC correction rewrites its counts in place.
  const FrameCalibrator::Report rep =
      calibrator_.calibrate(cal, FrameInfo{s.probe, s.sequence, s.start_time, s.params, s.sun_pulse_time},
                            std::span<int32_t>(s.b1.data(), s.n), std::span<int32_t>(s.b2.data(), s.n),
                            std::span<int32_t>(s.b3.data(), s.n), &out_);
  if (harmonics_) count_harmonics(s, rep);
  if (rep.from_spin_model) counters_.spin_model_frames.fetch_add(1, std::memory_order_relaxed);
  if (rep.beyond_spin_model)
    counters_.spin_model_extrapolated.fetch_add(rep.beyond_spin_model, std::memory_order_relaxed);
  if (rep.dac.jumps) counters_.dac_jumps[s.probe].fetch_add(rep.dac.jumps, std::memory_order_relaxed);
  if (rep.spin_tone_corrected) {
    counters_.spin_tone_estimated[s.probe].fetch_add(rep.spin_tone_corrected, std::memory_order_relaxed);
  }
  if (rep.dac.corrections) {
    counters_.dac_corrections[s.probe].fetch_add(rep.dac.corrections, std::memory_order_relaxed);
  }
  if (rep.apply.bz_unavailable) {
    counters_.bz_unavailable[s.probe].fetch_add(rep.apply.bz_unavailable, std::memory_order_relaxed);
  }
  if (!send(s, kProbeNames[s.probe], out_, true)) return;  // not sent: no products either
  publish_products(s, rep.phases);
}

}  // namespace fgmcal::details
