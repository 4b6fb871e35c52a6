// The client side of fgmcald's CURVE output, for the project's own
// subscribers (fgm-sub, fgm-record, fgm-archive; clients/python does the same):
// the keys, and a SUB socket that comes back after a refused handshake.
//
// Keys: --server-key FILE is the daemon's PREFIX.pub from `fgmcald keygen`
// (one Z85 key; a key file's `public = "..."` is taken too); --client-key FILE
// is a PREFIX.key (public and secret), refused when its mode lets group or
// others read it (as ssh refuses such a private key).
//
// Why the socket reconnects by itself: libzmq (4.3.4) ends a connecting
// session whose CURVE handshake failed (a refused key: ZAP 400) and never
// tries again: no event, no frame, for good. ReconnectingSubscriber watches
// its socket's monitor and after a failed handshake makes a new connection
// itself, 1 s later, then 2, 4, ... up to 30 s while the refusals go on; a
// handshake that succeeds resets the delay. Each refusal is counted and
// logged with libzmq's reason (at most one line per attempt).
// Thread-safety: one thread uses a ReconnectingSubscriber.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <zmq.hpp>

#include "fgmcal/curve_auth.h"
#include "fgmcal/status.h"
#include "fgmcal/zmq_transport.h"

namespace fgmcal::transport {

// Reads the server's public key and the client's key pair (see above) into
// `opts` (curve_server_key, curve_public, curve_secret). Both or neither:
// one without the other is an error naming the missing flag.
Status load_client_keys(const std::string& server_key_file, const std::string& client_key_file, SocketOptions* opts);

class ReconnectingSubscriber {
 public:
  using LogFn = std::function<void(const std::string&)>;
  static constexpr std::chrono::milliseconds kFirstRetry{1000}, kLongestRetry{30000};

  // A SUB (opts.bind false: connects) to `endpoint`, monitored.
  static Result<std::unique_ptr<ReconnectingSubscriber>> open(zmq::context_t& ctx, const std::string& endpoint,
                                                              const SocketOptions& opts, LogFn log);
  ~ReconnectingSubscriber();
  ReconnectingSubscriber(const ReconnectingSubscriber&) = delete;
  ReconnectingSubscriber& operator=(const ReconnectingSubscriber&) = delete;

  // recv_frame (zmq_transport.h) that first reads the monitor and, when a
  // retry is due, reconnects. Waits at most timeout_ms.
  RecvStatus recv(zmq::message_t& topic, zmq::message_t& payload, bool* has_topic, int timeout_ms);

  uint64_t handshake_failures() const { return failures_; }
  uint64_t reconnects() const { return reconnects_; }

 private:
  ReconnectingSubscriber() = default;
  void read_monitor();
  void reconnect();

  std::string endpoint_;
  bool connecting_ = true;
  LogFn log_;
  zmq::socket_t sub_, monitor_;
  std::optional<std::chrono::steady_clock::time_point> retry_at_;
  std::chrono::milliseconds delay_ = kFirstRetry;
  uint64_t failures_ = 0, reconnects_ = 0;
};

}  // namespace fgmcal::transport
