#include "receiver.h"

#include <cstring>
#include <thread>

#include "fgmcal/raw_frame_check.h"
#include "fgmcal/zmq_transport.h"

namespace fgmcal::details {

Receiver::Receiver(const DaemonConfig& cfg, DaemonCounters& counters, Handoff& handoff,
                   std::shared_ptr<spdlog::logger> log)
    : cfg_(cfg), counters_(counters), handoff_(handoff), limited_(std::move(log)) {}

void Receiver::attach(zmq::socket_t sub, zmq::socket_t monitor) {
  sub_ = std::move(sub);
  monitor_ = std::move(monitor);
}

void Receiver::reject(Reject r, std::string_view detail, std::string_view in_dir) {
  counters_.add_reject(r);
  limited_.warn(RateLimitedLog::key_of(r), [&] {
    std::string m = std::string("input rejected (") + reject_name(r) + "): ";
    m += detail;
    if (!in_dir.empty()) m.append(" in ").append(in_dir);
    return m;
  });
}

void Receiver::drain_monitor() {
  // libzmq drops a peer that sends more than ZMQ_MAXMSGSIZE (or breaks the
  // protocol) and ends a connecting session whose handshake failed; the
  // monitor makes both counted, logged events.
  while (auto e = transport::next_monitor_event(monitor_)) {
    std::string why;
    if (e->id == ZMQ_EVENT_DISCONNECTED) {
      counters_.peer_disconnects.fetch_add(1, std::memory_order_relaxed);
      limited_.warn(RateLimitedLog::kKeyPeerDisconnected, [&] {
        return "input peer disconnected (closed, restarted, or sent more than ZMQ_MAXMSGSIZE = " +
               std::to_string(cfg_.max_message_bytes() * 2) + " bytes)";
      });
      // libzmq reconnects by itself after an ordinary disconnect, and says
      // so (CONNECT_DELAYED/CONNECT_RETRIED/CONNECTED) at once; after a
      // protocol error on a connecting socket (4.3.4) it says nothing and
      // never reconnects. Give it 300 ms to speak.
      if (!cfg_.input_bind) reconnect_due_ = Clock::now() + std::chrono::milliseconds(300);
    } else if (transport::handshake_failure(*e, &why)) {
      counters_.auth_handshake_failed_input.fetch_add(1, std::memory_order_relaxed);
      limited_.warn(RateLimitedLog::kKeyHandshake,
                    [&] { return "input handshake with " + e->address + " failed: " + why; });
      // A connecting session whose handshake failed is over for good in
      // libzmq 4.3.4: try again in a second (the peer may be fixed by then).
      if (!cfg_.input_bind) reconnect_due_ = Clock::now() + std::chrono::seconds(1);
    } else if (e->id == ZMQ_EVENT_CONNECTED || e->id == ZMQ_EVENT_CONNECT_DELAYED ||
               e->id == ZMQ_EVENT_CONNECT_RETRIED) {
      // (CONNECTED comes before the handshake: a failure after it sets the timer again.)
      reconnect_due_.reset();
    }
  }
}

void Receiver::reconnect() {
  // libzmq 4.3.4 ends a *connecting* session on a protocol error (a message
  // above ZMQ_MAXMSGSIZE) and does not reconnect by itself: the input would
  // stay dead while /healthz says 200. A new connection to the same endpoint
  // restores it (subscriptions belong to the socket and are kept). After an
  // ordinary disconnect libzmq would reconnect anyway; doing it here too is harmless.
  reconnect_due_.reset();
  try {
    sub_.disconnect(cfg_.input_endpoint);
  } catch (const zmq::error_t&) {
    // the session is gone already (the protocol-error case): nothing to undo
  }
  try {
    sub_.connect(cfg_.input_endpoint);
    counters_.input_reconnects.fetch_add(1, std::memory_order_relaxed);
  } catch (const zmq::error_t& e) {
    limited_.warn(RateLimitedLog::kKeyReconnectFailed,
                  [&] { return "input " + cfg_.input_endpoint + ": reconnect failed: " + e.what(); });
  }
}

void Receiver::check_revocation() {
  if (!revocations_) return;
  const uint64_t g = revocations_->load(std::memory_order_acquire);
  if (g == seen_revocations_) return;
  SocketPair sockets(std::move(sub_), std::move(monitor_));
  const Status st = remake_sockets(sockets, remake_, &stop_);
  sub_ = std::move(sockets.first);
  monitor_ = std::move(sockets.second);
  if (!st.is_ok()) {  // tried again at the next turn
    limited_.warn(RateLimitedLog::kKeyRebindFailed,
                  [&] { return "input: cannot rebind after a revocation: " + st.message(); });
    return;
  }
  reconnect_due_.reset();
  seen_revocations_ = g;
  counters_.auth_connections_cut.fetch_add(1, std::memory_order_relaxed);
  limited_.warn(RateLimitedLog::kKeyRevocation,
                [] { return "input: a key was revoked: open connections cut, socket rebound"; });
}

bool Receiver::note_sequence(size_t p, uint64_t seq) {
  const SequenceTracker::Event e = sequences_.note(p, seq);
  if (e.missing) {
    counters_.seq_gaps[p].fetch_add(e.missing, std::memory_order_relaxed);
    counters_.seq_gap_events[p].fetch_add(1, std::memory_order_relaxed);
  }
  if (e.reset) counters_.seq_resets[p].fetch_add(1, std::memory_order_relaxed);
  return e.reset;
}

FrameSlot* Receiver::acquire_slot(size_t probe) {
  FrameSlot* s = handoff_.ring.write_slot();
  if (s) return s;
  counters_.ring_full_waits.fetch_add(1, std::memory_order_relaxed);
  if (cfg_.policy == OverflowPolicy::kDropNewest) {
    counters_.dropped_newest.fetch_add(1, std::memory_order_relaxed);
    counters_.dropped_newest_per_probe[probe].fetch_add(1, std::memory_order_relaxed);
    limited_.warn(RateLimitedLog::kKeyDropNewest,
                  [] { return "ring full: dropping newest frames (ring.policy = drop-newest)"; });
    return nullptr;
  }
  if (cfg_.policy == OverflowPolicy::kDropOldest) {
    handoff_.drop_oldest_requests.fetch_add(1, std::memory_order_release);
    handoff_.frame_ready.ring();  // the worker may be asleep on an empty-looking ring
    limited_.warn(RateLimitedLog::kKeyDropOldest,
                  [] { return "ring full: dropping oldest frames (ring.policy = drop-oldest)"; });
  }
  // block: sleep until the worker frees a slot; meanwhile ZeroMQ queues and then pushes back.
  while (!(s = handoff_.ring.write_slot())) {
    const uint32_t seen = handoff_.space_free.arm();
    if (!(s = handoff_.ring.write_slot())) handoff_.space_free.wait(seen, std::chrono::milliseconds(100));
    handoff_.space_free.disarm();
    if (s) break;
  }
  return s;
}

void Receiver::run() {
  // frames_in counts accepted frames that entered the ring; rejects and
  // drop-newest are counted separately, so in = out + dropped_oldest.
  zmq::message_t topic, payload;
  bool has_topic = false;
  while (true) {
    check_revocation();
    drain_monitor();
    // disconnect() drops what the dead session left queued: reconnect only
    // once that has been read (nothing pending), else look again shortly.
    if (reconnect_due_ && Clock::now() >= *reconnect_due_) {
      if (sub_.get(zmq::sockopt::events) & ZMQ_POLLIN)
        reconnect_due_ = Clock::now() + std::chrono::milliseconds(100);
      else
        reconnect();
    }
    // At a stop request, read nothing more: what is queued in the socket keeps
    // coming while a feed runs, so "take what is queued" has no bound. The
    // 100 ms timeout bounds how long a stop request waits (10 wake-ups/s idle).
    if (stop_.load(std::memory_order_acquire)) break;
    const auto st = transport::recv_frame(sub_, topic, payload, &has_topic, 100);
    if (st == transport::RecvStatus::kTimeout) continue;
    if (st == transport::RecvStatus::kError) {
      // Not a time-out: counted, logged (rate-limited), and not retried at
      // once, so an error that persists cannot turn this loop into a spin.
      counters_.input_errors.fetch_add(1, std::memory_order_relaxed);
      limited_.warn(RateLimitedLog::kKeyReceiveError,
                    [] { return "input: a receive failed (ZeroMQ error); retrying in 10 ms"; });
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      continue;
    }
    const Clock::time_point t_recv = Clock::now();
    counters_.messages_in.fetch_add(1, std::memory_order_relaxed);
    counters_.last_input_ns.store(static_cast<uint64_t>(t_recv.time_since_epoch().count()), std::memory_order_relaxed);
    counters_.bytes_in.fetch_add(payload.size(), std::memory_order_relaxed);
    if (st == transport::RecvStatus::kTooManyParts) {
      reject(Reject::kTooManyParts, "message with more than two parts");
      continue;
    }
    // A probe has a cal file once the watcher published its first version
    // (release after the registry holds it, so the worker will find it).
    uint32_t with_cal = 0;
    for (size_t p = 0; p < kNumProbes; ++p)
      if (counters_.cal_version[p].load(std::memory_order_acquire) != 0) with_cal |= 1u << p;
    Acceptance a = accept_frame(payload.data(), payload.size(), cfg_.max_samples, with_cal, &raw_, &view_);
    if (auto* r = std::get_if<Rejection>(&a)) {
      reject(r->reason, r->detail, r->reason == Reject::kNoCal ? std::string_view(cfg_.cal_dir) : std::string_view());
      continue;
    }
    const AcceptedFrame& f = std::get<AcceptedFrame>(a);
    // Only accepted frames move the sequence state.
    const bool restarted = note_sequence(f.probe, view_.sequence);
    FrameSlot* slot = acquire_slot(f.probe);
    if (!slot) {
      pending_reset_[f.probe] |= restarted;
      continue;
    }
    const size_t n = view_.n[0];
    slot->params = f.params;
    slot->probe = f.probe;
    slot->sequence = view_.sequence;
    slot->start_time = view_.start_time;
    slot->sun_pulse_time = view_.sun_pulse_time;
    slot->sequence_reset = restarted || pending_reset_[f.probe];
    pending_reset_[f.probe] = false;
    slot->n = n;
    slot->received = t_recv;
    // The one copy of the counts: from the received message (read in place,
    // not parsed into a RawFrame first) into the slot, where they are aligned
    // for the kernel and writable for the DAC correction.
    view_.copy_counts(0, slot->b1.data());
    view_.copy_counts(1, slot->b2.data());
    view_.copy_counts(2, slot->b3.data());
    counters_.frames_in.fetch_add(1, std::memory_order_relaxed);
    counters_.samples_in.fetch_add(n, std::memory_order_relaxed);
    counters_.frames_per_probe[f.probe].fetch_add(1, std::memory_order_relaxed);
    counters_.samples_per_probe[f.probe].fetch_add(n, std::memory_order_relaxed);
    handoff_.ring.publish();
    handoff_.frame_ready.ring();
    const uint64_t depth = handoff_.ring.size_approx();
    counters_.ring_depth.store(depth, std::memory_order_relaxed);
    counters_.note_ring_depth(depth);
  }
  handoff_.input_done.store(true, std::memory_order_release);
  handoff_.frame_ready.ring();
}

void Receiver::close() {
  transport::stop_monitor(sub_, monitor_);
  sub_.close();
}

}  // namespace fgmcal::details
