// Cutting a socket's open connections after its allow-list lost a key (ZAP
// runs at the handshake only): the socket and its monitor are closed and
// made again. Shared by the receiver (a bound CURVE input) and the worker
// (the output); each calls it from its own thread, on its own sockets.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <thread>
#include <utility>
#include <zmq.hpp>

#include "fgmcal/status.h"
#include "fgmcal/zmq_transport.h"

namespace fgmcal::details {

using SocketPair = std::pair<zmq::socket_t, zmq::socket_t>;  // the socket, its monitor (PAIR)
using RemakeSockets = std::function<Result<SocketPair>()>;

// The old socket's queued messages are dropped: its subscribers reconnect to the new one.
inline constexpr int kNoLinger = 0;

// Closes `sockets` and makes them again with remake(), retrying every 10 ms
// for up to 1 s (libzmq's I/O thread releases a TCP port shortly after the
// close) or until *stop. Returns ok, or the last attempt's error (the sockets
// are then closed: sends fail and are counted; the caller tries again later).

inline Status remake_sockets(SocketPair& sockets, const RemakeSockets& remake, const std::atomic<bool>* stop) {
  transport::stop_monitor(sockets.first, sockets.second);
  if (sockets.first) {  // closed already when the previous attempt failed
    zmq_setsockopt(sockets.first.handle(), ZMQ_LINGER, &kNoLinger, sizeof kNoLinger);  // C API: no exception
    sockets.first.close();
  }
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (true) {
    auto fresh = remake();
    if (fresh.is_ok()) {
      sockets = std::move(fresh.value());
      return Status::ok();
    }
    if (std::chrono::steady_clock::now() >= until || (stop && stop->load(std::memory_order_acquire))) {
      return fresh.status();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace fgmcal::details
