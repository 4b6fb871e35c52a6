// ZeroMQ transport helpers over cppzmq: socket set-up and the two-part
// [topic, payload] framing of the wire contract.
//
// Errors at set-up are Status values naming the endpoint; per-message results
// are enums ("timeout" and "would block" are values, not errors). cppzmq
// exceptions never leave this layer.
// Thread-safety: a socket belongs to one thread (ZeroMQ's rule).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>
#include <zmq.hpp>

#include "fgmcal/status.h"

namespace fgmcal::transport {

struct SocketOptions {
  int hwm = 1000;                             // ZMQ_SNDHWM / ZMQ_RCVHWM (messages)
  int linger_ms = 0;                          // ZMQ_LINGER
  int64_t max_message_bytes = -1;             // ZMQ_MAXMSGSIZE (SUB); -1 = unlimited
  bool nodrop = false;                        // ZMQ_XPUB_NODROP (PUB): back-pressure instead of dropping at HWM
  bool xpub_verbose = false;                  // ZMQ_XPUB_VERBOSE (XPUB): every subscription seen, not one per topic
  bool bind = false;                          // bind instead of connect
  std::vector<std::string> subscribe = {""};  // SUB: subscription prefixes ({""}: everything; {}: nothing)
  // CURVE: server (public+secret set, server_key empty) or client (server_key set).
  std::string curve_public, curve_secret, curve_server_key;
  std::string zap_domain = "fgmcald";
};

// Returns true iff `endpoint` has a transport ZeroMQ can use here (tcp://, ipc://, inproc://).
bool valid_endpoint(std::string_view endpoint);

// A SUB socket connected (or bound) to `endpoint`, or an error naming it.
Result<zmq::socket_t> make_socket(zmq::context_t& ctx, zmq::socket_type type, const std::string& endpoint,
                                  const SocketOptions& opts);

enum class RecvStatus { kMessage, kTimeout, kTooManyParts, kError };

// Receives one message of one or two parts into `payload` (and `topic` when
// two parts). Waits at most `timeout_ms` (0 = do not wait).
RecvStatus recv_frame(zmq::socket_t& s, zmq::message_t& topic, zmq::message_t& payload, bool* has_topic,
                      int timeout_ms);

enum class SendStatus { kSent, kWouldBlock, kError };

// Sends [topic, payload] without blocking. kWouldBlock iff the first part
// could not be queued (HWM with nodrop); once the first part is queued the
// second is retried until it is, so a message is never half sent.
SendStatus send_two_part(zmq::socket_t& s, std::string_view topic, const void* data, size_t size);
// The same, for a payload ZeroMQ takes without copying (a message made on a
// buffer of ours with a free function, zmq_msg_init_data). On kSent the
// message is ZeroMQ's and `payload` is left empty; on kWouldBlock nothing was
// queued and `payload` is unchanged, to be sent again.
SendStatus send_two_part(zmq::socket_t& s, std::string_view topic, zmq::message_t& payload);

// The socket-monitor events of a failed handshake (a refused key, a wrong
// server key, plain against CURVE), which libzmq reports nowhere else.
inline constexpr int kHandshakeFailedEvents =
    ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL | ZMQ_EVENT_HANDSHAKE_FAILED_AUTH;

struct MonitorEvent {
  uint16_t id = 0;
  int32_t value = 0;  // errno, protocol error code or ZAP status code, by event
  std::string address;
};
// A PAIR socket receiving libzmq's `events` for `s` (zmq_socket_monitor on
// the inproc endpoint `endpoint`, unique per monitored socket); an empty
// socket when libzmq refuses (the events are then not seen, nothing else).
zmq::socket_t monitor_socket(zmq::context_t& ctx, zmq::socket_t& s, const std::string& endpoint, int events);
// Stops `s`'s monitor, then closes the monitor's reader `monitor`; call it
// before closing `s`. In this order because libzmq's I/O thread sends each
// event to the monitor with a blocking send: an event for a monitor whose
// reader is gone blocks that thread, and with it every socket of the context
// (seen: a refused handshake during a key revocation froze fgmcald's input).
void stop_monitor(zmq::socket_t& s, zmq::socket_t& monitor);
// Reads one pending event of a socket monitor (PAIR) without waiting.
std::optional<MonitorEvent> next_monitor_event(zmq::socket_t& monitor);
// True iff `e` is a failed handshake; `why` then says what failed, in words.
bool handshake_failure(const MonitorEvent& e, std::string* why);

// XPUB: waits until `n` subscriptions have arrived (the socket must be
// XPUB_VERBOSE to see duplicates) or `timeout_s` passed. Returns how many came,
// so a publisher never sends into the void before its receivers are there.
unsigned wait_for_subscribers(zmq::socket_t& xpub, unsigned n, double timeout_s,
                              const std::atomic<bool>* stop = nullptr);

}  // namespace fgmcal::transport
