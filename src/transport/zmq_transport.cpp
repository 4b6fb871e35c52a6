#include "fgmcal/zmq_transport.h"

#include <cstring>
#include <thread>

namespace fgmcal::transport {

bool valid_endpoint(std::string_view e) {
  for (std::string_view p : {"tcp://", "ipc://", "inproc://"}) {
    if (e.size() > p.size() && e.substr(0, p.size()) == p) return true;
  }
  return false;
}

Result<zmq::socket_t> make_socket(zmq::context_t& ctx, zmq::socket_type type, const std::string& endpoint,
                                  const SocketOptions& o) {
  if (!valid_endpoint(endpoint)) {
    return Status::invalid_argument("endpoint '" + endpoint +
                                    "': expected tcp://HOST:PORT, ipc://PATH or inproc://NAME");
  }
  try {
    zmq::socket_t s(ctx, type);
    s.set(zmq::sockopt::linger, o.linger_ms);
    if (!o.curve_secret.empty()) {
      if (o.curve_server_key.empty()) {
        s.set(zmq::sockopt::curve_server, 1);
        s.set(zmq::sockopt::curve_secretkey, o.curve_secret);
        s.set(zmq::sockopt::zap_domain, o.zap_domain);
      } else {
        s.set(zmq::sockopt::curve_serverkey, o.curve_server_key);
        s.set(zmq::sockopt::curve_publickey, o.curve_public);
        s.set(zmq::sockopt::curve_secretkey, o.curve_secret);
      }
    }
    if (type == zmq::socket_type::sub || type == zmq::socket_type::xsub) {
      s.set(zmq::sockopt::rcvhwm, o.hwm);
      if (o.max_message_bytes > 0) s.set(zmq::sockopt::maxmsgsize, o.max_message_bytes);
      if (type == zmq::socket_type::sub)
        for (const std::string& prefix : o.subscribe) s.set(zmq::sockopt::subscribe, prefix);
    } else {
      s.set(zmq::sockopt::sndhwm, o.hwm);
      if (o.nodrop && (type == zmq::socket_type::pub || type == zmq::socket_type::xpub)) {
        s.set(zmq::sockopt::xpub_nodrop, 1);
      }
      if (o.xpub_verbose && type == zmq::socket_type::xpub) s.set(zmq::sockopt::xpub_verbose, 1);
    }
    if (o.bind)
      s.bind(endpoint);
    else
      s.connect(endpoint);
    return s;
  } catch (const zmq::error_t& e) {
    return Status::unavailable("endpoint '" + endpoint + "': " + (o.bind ? "bind" : "connect") +
                               " failed: " + e.what());
  }
}

RecvStatus recv_frame(zmq::socket_t& s, zmq::message_t& topic, zmq::message_t& payload, bool* has_topic,
                      int timeout_ms) {
  try {
    if (timeout_ms > 0) {
      zmq::pollitem_t item{s.handle(), 0, ZMQ_POLLIN, 0};
      if (zmq::poll(&item, 1, std::chrono::milliseconds(timeout_ms)) == 0) return RecvStatus::kTimeout;
    }
    if (!s.recv(payload, zmq::recv_flags::dontwait)) return RecvStatus::kTimeout;
    *has_topic = false;
    if (!payload.more()) return RecvStatus::kMessage;
    // Two parts: the first was the topic.
    topic.move(payload);
    if (!s.recv(payload, zmq::recv_flags::none)) return RecvStatus::kError;
    *has_topic = true;
    if (!payload.more()) return RecvStatus::kMessage;
    zmq::message_t rest;  // drain the remaining parts of the malformed message
    do {
      if (!s.recv(rest, zmq::recv_flags::none)) break;
    } while (rest.more());
    return RecvStatus::kTooManyParts;
  } catch (const zmq::error_t&) {
    return RecvStatus::kError;
  }
}

SendStatus send_two_part(zmq::socket_t& s, std::string_view topic, const void* data, size_t size) {
  try {
    if (!s.send(zmq::const_buffer(topic.data(), topic.size()), zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
      return SendStatus::kWouldBlock;
    }
    while (!s.send(zmq::const_buffer(data, size), zmq::send_flags::dontwait)) std::this_thread::yield();
    return SendStatus::kSent;
  } catch (const zmq::error_t&) {
    return SendStatus::kError;
  }
}

SendStatus send_two_part(zmq::socket_t& s, std::string_view topic, zmq::message_t& payload) {
  try {
    if (!s.send(zmq::const_buffer(topic.data(), topic.size()), zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
      return SendStatus::kWouldBlock;
    }
    // cppzmq leaves the message untouched on EAGAIN and empties it once sent.
    while (!s.send(payload, zmq::send_flags::dontwait)) std::this_thread::yield();
    return SendStatus::kSent;
  } catch (const zmq::error_t&) {
    return SendStatus::kError;
  }
}

zmq::socket_t monitor_socket(zmq::context_t& ctx, zmq::socket_t& s, const std::string& endpoint, int events) {
  zmq::socket_t monitor;
  try {
    if (zmq_socket_monitor(s.handle(), endpoint.c_str(), events) == 0) {
      monitor = zmq::socket_t(ctx, zmq::socket_type::pair);
      monitor.set(zmq::sockopt::linger, 0);
      monitor.connect(endpoint);
    }
  } catch (const zmq::error_t&) {
    monitor = zmq::socket_t();
  }
  return monitor;
}

void stop_monitor(zmq::socket_t& s, zmq::socket_t& monitor) {
  if (s) zmq_socket_monitor(s.handle(), nullptr, 0);  // C API: no exception; fails only for a closed socket
  if (monitor) monitor.close();
}

std::optional<MonitorEvent> next_monitor_event(zmq::socket_t& monitor) {
  if (!monitor) return std::nullopt;
  try {
    zmq::message_t event, addr;
    if (!monitor.recv(event, zmq::recv_flags::dontwait)) return std::nullopt;
    if (event.more()) (void)monitor.recv(addr, zmq::recv_flags::dontwait);
    MonitorEvent e;
    if (event.size() >= 6) {
      std::memcpy(&e.id, event.data(), 2);
      std::memcpy(&e.value, static_cast<const char*>(event.data()) + 2, 4);
    }
    e.address = addr.to_string();
    return e;
  } catch (const zmq::error_t&) {
    return std::nullopt;
  }
}

bool handshake_failure(const MonitorEvent& e, std::string* why) {
  switch (e.id) {
    case ZMQ_EVENT_HANDSHAKE_FAILED_AUTH:
      *why = "the server refused our key (ZAP status " + std::to_string(e.value) + ")";
      return true;
    case ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL:
      *why = "protocol error " + std::to_string(e.value) +
             " (a wrong server key, CURVE against plain, or a corrupted handshake)";
      return true;
    case ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL:
      *why = std::string("no detail (") + std::strerror(e.value) + ")";
      return true;
    default:
      return false;
  }
}

unsigned wait_for_subscribers(zmq::socket_t& s, unsigned n, double timeout_s, const std::atomic<bool>* stop) {
  unsigned subs = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  try {
    while (subs < n && std::chrono::steady_clock::now() < deadline && !(stop && stop->load())) {
      zmq::pollitem_t it{s.handle(), 0, ZMQ_POLLIN, 0};
      if (zmq::poll(&it, 1, std::chrono::milliseconds(50)) > 0) {
        zmq::message_t m;
        // A subscription message starts with byte 1 (0 is an unsubscription).
        if (s.recv(m, zmq::recv_flags::dontwait) && m.size() > 0 && m.data<uint8_t>()[0] == 1) ++subs;
      }
    }
  } catch (const zmq::error_t&) {
  }
  return subs;
}

}  // namespace fgmcal::transport
