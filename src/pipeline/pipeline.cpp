#include "fgmcal/pipeline.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <vector>
#include <zmq.hpp>

#include "fgm.pb.h"
#include "fgmcal/calibrator.h"
#include "fgmcal/curve_auth.h"
#include "fgmcal/fgm_header.h"
#include "fgmcal/frame_calibrator.h"
#include "fgmcal/raw_frame_check.h"
#include "fgmcal/sequence_tracker.h"
#include "fgmcal/spsc_ring.h"
#include "fgmcal/zmq_transport.h"

namespace fgmcal {
namespace {

namespace pb = themis::fgm::v1;
using Clock = std::chrono::steady_clock;

struct FrameSlot {
  uint8_t probe = 0;
  uint64_t sequence = 0;
  double start_time = 0.0;
  double sun_pulse_time = 0.0;
  Clock::time_point received{};
  bool sequence_reset = false;  // the source restarted: the worker restarts the probe's DAC series
  SampleParams params;
  size_t n = 0;
  std::vector<int32_t> b1, b2, b3;  // capacity max_samples, reserved at start-up
};

// At most one log line per reason per period; the rest are counted only.
class RateLimitedLog {
 public:
  explicit RateLimitedLog(std::shared_ptr<spdlog::logger> log) : log_(std::move(log)) {}
  void warn(size_t key, const std::string& msg) {
    const auto now = Clock::now();
    Entry& e = entries_[key % entries_.size()];
    if (e.last.time_since_epoch().count() != 0 && now - e.last < std::chrono::seconds(5)) {
      ++e.suppressed;
      return;
    }
    if (e.suppressed)
      log_->warn("{} ({} more like this suppressed)", msg, e.suppressed);
    else
      log_->warn("{}", msg);
    e.last = now;
    e.suppressed = 0;
  }

 private:
  struct Entry {
    Clock::time_point last{};
    uint64_t suppressed = 0;
  };
  std::shared_ptr<spdlog::logger> log_;
  std::array<Entry, 32> entries_{};  // keys: 0..10 reject reasons, 20.. other events
};

}  // namespace

struct Pipeline::Impl {
  Impl(Pipeline& p, std::shared_ptr<spdlog::logger> l)
      : owner(p),
        cfg(p.cfg_),
        counters(p.counters_),
        log(std::move(l)),
        limited(log),
        limited_worker(log),
        ring(cfg.ring_slots,
             [&](FrameSlot& s) {
               s.b1.resize(cfg.max_samples);
               s.b2.resize(cfg.max_samples);
               s.b3.resize(cfg.max_samples);
             }),
        calibrator(cfg.cal, p.dac_table_),
        watcher(cfg.cal_dir, cfg.reload_poll_ms, p.registry_, p.counters_, [this](bool err, const std::string& m) {
          if (err)
            log->error("cal: {}", m);
          else
            log->info("cal: {}", m);
        }) {}

  Pipeline& owner;
  const DaemonConfig& cfg;
  DaemonCounters& counters;
  std::shared_ptr<spdlog::logger> log;
  RateLimitedLog limited;         // receiver thread only
  RateLimitedLog limited_worker;  // worker thread only
  zmq::context_t ctx{1};
  std::unique_ptr<ZapHandler> zap;  // declared after ctx: stopped before the context closes
  zmq::socket_t sub, pub;
  zmq::socket_t sub_monitor;  // PAIR: libzmq's events for `sub` (receiver thread only)
  SpscRing<FrameSlot> ring;
  FrameCalibrator calibrator;  // worker only
  pb::SslFrame dsl_out;        // worker only
  std::array<std::string, kNumProbes> dsl_topics{"dsl/tha", "dsl/thb", "dsl/thc", "dsl/thd", "dsl/the"};
  CalWatcher watcher;
  std::thread rx_thread, worker_thread;
  std::atomic<bool> stop_rx{false};
  std::atomic<bool> rx_done{false};
  std::atomic<uint64_t> drop_oldest_requests{0};
  SequenceTracker sequences;                     // receiver only
  std::array<bool, kNumProbes> pending_reset{};  // receiver only: restart seen on a dropped frame

  void reject(Reject r, const std::string& detail) {
    counters.add_reject(r);
    limited.warn(static_cast<size_t>(r), std::string("input rejected (") + reject_name(r) + "): " + detail);
  }

  bool validate(const pb::RawFrame& raw, SampleParams& p) {
    std::string detail;
    const Reject r = check_raw_frame(raw, cfg.max_samples, &p, &detail);
    if (r == Reject::kCount) return true;
    reject(r, detail);
    return false;
  }

  static void fill(const pb::RawFrame& raw, int probe, const SampleParams& p, FrameSlot& slot) {
    const size_t n = static_cast<size_t>(raw.b1_size());
    slot.params = p;
    slot.probe = static_cast<uint8_t>(probe);
    slot.sequence = raw.sequence();
    slot.start_time = raw.start_time();
    slot.sun_pulse_time = raw.sun_pulse_time();
    slot.n = n;
    std::memcpy(slot.b1.data(), raw.b1().data(), n * sizeof(int32_t));
    std::memcpy(slot.b2.data(), raw.b2().data(), n * sizeof(int32_t));
    std::memcpy(slot.b3.data(), raw.b3().data(), n * sizeof(int32_t));
  }

  // Only accepted frames reach here: a rejected frame must not move the sequence state.
  bool note_sequence(int probe, uint64_t seq) {
    const size_t p = static_cast<size_t>(probe);
    const SequenceTracker::Event e = sequences.note(p, seq);
    if (e.missing) {
      counters.seq_gaps[p].fetch_add(e.missing, std::memory_order_relaxed);
      counters.seq_gap_events[p].fetch_add(1, std::memory_order_relaxed);
    }
    if (e.reset) counters.seq_resets[p].fetch_add(1, std::memory_order_relaxed);
    return e.reset;
  }

  void receive_loop() {
    // frames_in counts accepted frames that entered the ring; rejects and
    // drop-newest are counted separately, so in = out + dropped_oldest + no_cal.
    pb::RawFrame raw;
    zmq::message_t topic, payload;
    bool has_topic = false;
    zmq::message_t event;
    while (true) {
      // libzmq drops a peer that sends more than ZMQ_MAXMSGSIZE (or breaks the
      // protocol); the monitor makes that a counted, logged event.
      while (sub_monitor && sub_monitor.recv(event, zmq::recv_flags::dontwait)) {
        zmq::message_t addr;
        if (event.more()) (void)sub_monitor.recv(addr, zmq::recv_flags::dontwait);
        if (event.size() >= 2) {
          uint16_t id;
          std::memcpy(&id, event.data(), 2);
          if (id == ZMQ_EVENT_DISCONNECTED) {
            counters.peer_disconnects.fetch_add(1, std::memory_order_relaxed);
            limited.warn(22, "input peer disconnected (closed, restarted, or sent more than ZMQ_MAXMSGSIZE = " +
                                 std::to_string(cfg.max_message_bytes() * 2) + " bytes)");
          }
        }
      }
      const bool stopping = stop_rx.load(std::memory_order_acquire);
      // While stopping, take only what is already queued in the socket.
      const auto st = transport::recv_frame(sub, topic, payload, &has_topic, stopping ? 0 : 100);
      if (st == transport::RecvStatus::kTimeout) {
        if (stopping) break;
        continue;
      }
      if (st == transport::RecvStatus::kError) {
        if (stopping) break;
        continue;
      }
      const Clock::time_point t_recv = Clock::now();
      counters.messages_in.fetch_add(1, std::memory_order_relaxed);
      counters.bytes_in.fetch_add(payload.size(), std::memory_order_relaxed);
      if (st == transport::RecvStatus::kTooManyParts) {
        reject(Reject::kTooManyParts, "message with more than two parts");
        continue;
      }
      if (!raw.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
        reject(Reject::kMalformed, "payload of " + std::to_string(payload.size()) + " bytes is not a RawFrame");
        continue;
      }
      const int probe = probe_index(raw.probe());
      if (probe < 0) {
        reject(Reject::kUnknownProbe, "probe '" + raw.probe().substr(0, 32) + "'");
        continue;
      }
      SampleParams params;
      if (!validate(raw, params)) continue;
      const bool restarted = note_sequence(probe, raw.sequence());
      FrameSlot* slot = acquire_slot();
      if (!slot) {
        // drop-newest (counted); a restart still reaches the worker with the next frame kept
        pending_reset[static_cast<size_t>(probe)] |= restarted;
        continue;
      }
      fill(raw, probe, params, *slot);
      slot->sequence_reset = restarted || pending_reset[static_cast<size_t>(probe)];
      pending_reset[static_cast<size_t>(probe)] = false;
      slot->received = t_recv;
      counters.frames_in.fetch_add(1, std::memory_order_relaxed);
      counters.samples_in.fetch_add(slot->n, std::memory_order_relaxed);
      counters.frames_per_probe[static_cast<size_t>(probe)].fetch_add(1, std::memory_order_relaxed);
      counters.samples_per_probe[static_cast<size_t>(probe)].fetch_add(slot->n, std::memory_order_relaxed);
      ring.publish();
      const uint64_t depth = ring.size_approx();
      counters.ring_depth.store(depth, std::memory_order_relaxed);
      counters.note_ring_depth(depth);
    }
    rx_done.store(true, std::memory_order_release);
  }

  // A free slot according to the overflow policy, or nullptr (drop-newest).
  FrameSlot* acquire_slot() {
    FrameSlot* s = ring.write_slot();
    if (s) return s;
    counters.ring_full_waits.fetch_add(1, std::memory_order_relaxed);
    if (cfg.policy == OverflowPolicy::kDropNewest) {
      counters.dropped_newest.fetch_add(1, std::memory_order_relaxed);
      limited.warn(20, "ring full: dropping newest frames (ring.policy = drop-newest)");
      return nullptr;
    }
    if (cfg.policy == OverflowPolicy::kDropOldest) {
      // Only the consumer may pop: ask it to discard the oldest frame.
      drop_oldest_requests.fetch_add(1, std::memory_order_release);
      limited.warn(21, "ring full: dropping oldest frames (ring.policy = drop-oldest)");
    }
    // block: wait for the worker; meanwhile ZeroMQ queues and then pushes back.
    while (!(s = ring.write_slot())) std::this_thread::sleep_for(std::chrono::microseconds(20));
    return s;
  }

  void worker_loop() {
    pb::SslFrame out;
    out.mutable_bx()->Reserve(static_cast<int>(cfg.max_samples));
    out.mutable_by()->Reserve(static_cast<int>(cfg.max_samples));
    out.mutable_bz()->Reserve(static_cast<int>(cfg.max_samples));
    std::vector<uint8_t> buf(cfg.max_samples * 3 * 9 + 4096);
    std::array<std::shared_ptr<const CalSnapshot>, kNumProbes> snaps{};
    uint64_t seen_gen = ~uint64_t{0};
    int idle = 0;
    while (true) {
      counters.worker_heartbeat.fetch_add(1, std::memory_order_relaxed);
      FrameSlot* s = ring.front();
      if (!s) {
        if (rx_done.load(std::memory_order_acquire) && !ring.front()) break;
        if (++idle < 64)
          std::this_thread::yield();
        else
          std::this_thread::sleep_for(std::chrono::microseconds(50));
        continue;
      }
      idle = 0;
      if (drop_oldest_requests.load(std::memory_order_acquire) > 0) {
        drop_oldest_requests.fetch_sub(1, std::memory_order_acq_rel);
        counters.dropped_oldest.fetch_add(1, std::memory_order_relaxed);
        ring.pop();
        continue;
      }
      // One acquire load per frame; snapshots refresh only after a reload, and
      // a frame is calibrated entirely with the snapshot taken here.
      const uint64_t gen = owner.registry_.generation();
      if (gen != seen_gen) {
        for (size_t p = 0; p < kNumProbes; ++p) snaps[p] = owner.registry_.get(p);
        seen_gen = gen;
      }
      if (cfg.null_forwarder) {
        publish_null(*s, out, buf);
        ring.pop();
        continue;
      }
      if (s->sequence_reset) calibrator.reset_probe(s->probe);
      const CalSnapshot* cal = snaps[s->probe].get();
      if (!cal) {
        counters.add_reject(Reject::kNoCal);
        limited_worker.warn(
            0, std::string("input rejected (no_cal): ") + kProbeNames[s->probe] + ": no cal file in " + cfg.cal_dir);
        ring.pop();
        continue;
      }
      publish(*s, *cal, out, buf);
      ring.pop();
      counters.ring_depth.store(ring.size_approx(), std::memory_order_relaxed);
    }
  }

  // The benchmark baseline: identical path minus record lookup and kernel.
  void publish_null(const FrameSlot& s, pb::SslFrame& out, std::vector<uint8_t>& buf) {
    const int n = static_cast<int>(s.n);
    out.mutable_bx()->Resize(n, 0.0);
    out.mutable_by()->Resize(n, 0.0);
    out.mutable_bz()->Resize(n, 0.0);
    double* x = out.mutable_bx()->mutable_data();
    double* y = out.mutable_by()->mutable_data();
    double* z = out.mutable_bz()->mutable_data();
    for (size_t i = 0; i < s.n; ++i) {
      x[i] = s.b1[i];
      y[i] = s.b2[i];
      z[i] = s.b3[i];
    }
    out.set_probe(kProbeNames[s.probe]);
    out.set_datatype(static_cast<pb::DataType>(s.params.type));
    out.set_sequence(s.sequence);
    out.set_start_time(s.start_time);
    out.set_sample_rate(s.params.rate_hz);
    send(s, kProbeNames[s.probe], out, buf);
  }

  void send(const FrameSlot& s, const char* topic, pb::SslFrame& out, std::vector<uint8_t>& buf, bool count = true) {
    const size_t size = out.ByteSizeLong();
    if (size > buf.size()) buf.resize(size);  // cannot happen: buf sized for max_samples
    out.SerializeWithCachedSizesToArray(buf.data());
    while (true) {
      const auto st = transport::send_two_part(pub, topic, buf.data(), size);
      if (st == transport::SendStatus::kSent) break;
      if (st == transport::SendStatus::kError) {
        counters.output_errors.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      // nodrop and a slow subscriber at its HWM: wait (this is the back-pressure).
      counters.output_waits.fetch_add(1, std::memory_order_relaxed);
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    if (count) {
      counters.frames_out.fetch_add(1, std::memory_order_relaxed);
      counters.samples_out.fetch_add(s.n, std::memory_order_relaxed);
      counters.frames_out_per_probe[s.probe].fetch_add(1, std::memory_order_relaxed);
      counters.samples_out_per_probe[s.probe].fetch_add(s.n, std::memory_order_relaxed);
      counters.observe_latency(std::chrono::duration<double>(Clock::now() - s.received).count());
    } else {
      counters.dsl_frames_out.fetch_add(1, std::memory_order_relaxed);
    }
  }

  void publish(FrameSlot& s, const CalSnapshot& cal, pb::SslFrame& out, std::vector<uint8_t>& buf) {
    // The slot is the worker's until pop(): the DAC correction rewrites its counts in place.
    const FrameCalibrator::Report rep = calibrator.calibrate(
        cal, FrameInfo{s.probe, s.sequence, s.start_time, s.params}, std::span<int32_t>(s.b1.data(), s.n),
        std::span<int32_t>(s.b2.data(), s.n), std::span<int32_t>(s.b3.data(), s.n), &out);
    if (rep.dac.jumps) counters.dac_jumps[s.probe].fetch_add(rep.dac.jumps, std::memory_order_relaxed);
    if (rep.dac.corrections)
      counters.dac_corrections[s.probe].fetch_add(rep.dac.corrections, std::memory_order_relaxed);
    if (rep.apply.bz_unavailable) {
      counters.bz_unavailable[s.probe].fetch_add(rep.apply.bz_unavailable, std::memory_order_relaxed);
    }
    send(s, kProbeNames[s.probe], out, buf, true);
    if (cfg.output_dsl) {
      if (s.sun_pulse_time == 0.0 || !std::isfinite(s.sun_pulse_time) || !(out.spin_period() > 0)) {
        counters.dsl_no_phase.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      despin_frame(out, s.sun_pulse_time, out.spin_period(), &dsl_out);
      send(s, dsl_topics[s.probe].c_str(), dsl_out, buf, false);
    }
  }
};

Pipeline::Pipeline(DaemonConfig cfg) : cfg_(std::move(cfg)) {}

Pipeline::~Pipeline() {
  if (impl_) {
    request_stop();
    wait();
  }
}

Status Pipeline::start() {
  auto log = spdlog::get("fgmcald");
  if (!log) log = spdlog::default_logger();
  if (!cfg_.dac_table.empty()) {
    auto t = DacTable::load(cfg_.dac_table);
    if (!t.is_ok()) return Status::invalid_argument("calibration.dac_table: " + t.status().message());
    dac_table_ = t.value();
  }
  impl_ = std::make_unique<Impl>(*this, log);
  CurveKeyPair keys;
  if (cfg_.curve_input || cfg_.curve_output) {
    auto k = load_curve_keypair(cfg_.curve_key_file);
    if (!k.is_ok()) return k.status();
    keys = k.value();
    const bool server = cfg_.curve_output || (cfg_.curve_input && cfg_.input_bind);
    if (server) {
      if (cfg_.curve_allowed_clients.empty()) {
        return Status::invalid_argument("security.allowed_clients is required for a CURVE server socket");
      }
      impl_->zap = std::make_unique<ZapHandler>(impl_->ctx, cfg_.curve_allowed_clients, counters_);
      if (auto st = impl_->zap->start(); !st.is_ok()) return st;
    }
  }
  transport::SocketOptions in;
  if (cfg_.curve_input) {
    in.curve_public = keys.public_key;
    in.curve_secret = keys.secret_key;
    if (!cfg_.input_bind) in.curve_server_key = cfg_.curve_input_server_key;
  }
  in.hwm = cfg_.input_hwm;
  in.bind = cfg_.input_bind;
  in.max_message_bytes = cfg_.max_message_bytes() * 2;  // ZeroMQ drops the peer above this; we count the rest
  auto sub = transport::make_socket(impl_->ctx, zmq::socket_type::sub, cfg_.input_endpoint, in);
  if (!sub.is_ok()) return Status::unavailable("input " + sub.status().message());
  if (!cfg_.input_probes.empty()) {
    // A shard: subscribe to its probes only (the topic is the probe name).
    sub.value().set(zmq::sockopt::unsubscribe, "");
    for (const std::string& p : cfg_.input_probes) sub.value().set(zmq::sockopt::subscribe, p);
  }
  transport::SocketOptions out;
  if (cfg_.curve_output) {
    out.curve_public = keys.public_key;
    out.curve_secret = keys.secret_key;
  }
  out.hwm = cfg_.output_hwm;
  out.bind = cfg_.output_bind;
  out.nodrop = cfg_.output_nodrop;
  out.linger_ms = cfg_.output_linger_ms;
  auto pub = transport::make_socket(impl_->ctx, zmq::socket_type::pub, cfg_.output_endpoint, out);
  if (!pub.is_ok()) return Status::unavailable("output " + pub.status().message());
  impl_->sub = std::move(sub.value());
  impl_->pub = std::move(pub.value());
  const std::string mon = "inproc://fgmcald.input.monitor";
  if (zmq_socket_monitor(impl_->sub.handle(), mon.c_str(), ZMQ_EVENT_DISCONNECTED) == 0) {
    impl_->sub_monitor = zmq::socket_t(impl_->ctx, zmq::socket_type::pair);
    impl_->sub_monitor.set(zmq::sockopt::linger, 0);
    impl_->sub_monitor.connect(mon);
  }
  impl_->watcher.set_bz_drift_probe_e_only(cfg_.cal.bz_drift_probe_e_only);
  cal_loaded_ = impl_->watcher.initial_load();
  impl_->watcher.start();
  impl_->worker_thread = std::thread([this] { impl_->worker_loop(); });
  impl_->rx_thread = std::thread([this] { impl_->receive_loop(); });
  return Status::ok();
}

void Pipeline::request_stop() {
  if (impl_) impl_->stop_rx.store(true, std::memory_order_release);
}

void Pipeline::wait() {
  if (!impl_) return;
  if (impl_->rx_thread.joinable()) impl_->rx_thread.join();
  if (impl_->worker_thread.joinable()) impl_->worker_thread.join();
  impl_->watcher.stop();
  if (impl_->sub_monitor) {
    zmq_socket_monitor(impl_->sub.handle(), nullptr, 0);
    impl_->sub_monitor.close();
  }
  impl_->sub.close();
  impl_->pub.close();  // linger flushes queued frames to subscribers
  if (impl_->zap) impl_->zap->stop();
  impl_->ctx.close();
}

}  // namespace fgmcal
