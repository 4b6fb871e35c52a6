#include "fgmcal/curve_client.h"

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>

namespace fgmcal::transport {
namespace {

// A PREFIX.pub: its first non-blank, non-comment line, or a key file's `public`.
Result<std::string> load_public_key(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::io_error(path + ": cannot open: " + std::strerror(errno));
  std::string line;
  while (std::getline(in, line)) {
    const size_t a = line.find_first_not_of(" \t\r");
    if (a == std::string::npos || line[a] == '#') continue;
    std::string key = line.substr(a, line.find_last_not_of(" \t\r") - a + 1);
    if (key.rfind("public", 0) == 0) {  // public = "..." (a key file)
      const size_t q1 = key.find('"'), q2 = key.rfind('"');
      if (q1 == std::string::npos || q2 <= q1) continue;
      key = key.substr(q1 + 1, q2 - q1 - 1);
    } else if (key.rfind("secret", 0) == 0) {
      continue;
    }
    uint8_t bin[32];
    if (key.size() != 40 || !zmq_z85_decode(bin, key.c_str()))
      return Status::parse_error(path + ": not a 40-character Z85 public key (expected the daemon's PREFIX.pub)");
    return key;
  }
  return Status::parse_error(path + ": empty (expected the daemon's PREFIX.pub from `fgmcald keygen`)");
}

}  // namespace

Status load_client_keys(const std::string& server_key_file, const std::string& client_key_file, SocketOptions* opts) {
  if (server_key_file.empty() && client_key_file.empty()) return Status::ok();
  if (server_key_file.empty())
    return Status::invalid_argument("--client-key needs --server-key (the daemon's PREFIX.pub)");
  if (client_key_file.empty())
    return Status::invalid_argument("--server-key needs --client-key (a PREFIX.key from `fgmcald keygen`)");
  struct stat st {};
  if (::stat(client_key_file.c_str(), &st) != 0)
    return Status::io_error(client_key_file + ": cannot open: " + std::strerror(errno));
  if (st.st_mode & (S_IRWXG | S_IRWXO)) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    return Status::invalid_argument(client_key_file + ": mode " + mode +
                                    " lets others read the secret key; chmod 600 it (fgmcald keygen writes 0600)");
  }
  auto server = load_public_key(server_key_file);
  if (!server.is_ok()) return server.status();
  auto pair = load_curve_keypair(client_key_file);
  if (!pair.is_ok()) return pair.status();
  opts->curve_server_key = server.value();
  opts->curve_public = pair.value().public_key;
  opts->curve_secret = pair.value().secret_key;
  return Status::ok();
}

Result<std::unique_ptr<ReconnectingSubscriber>> ReconnectingSubscriber::open(zmq::context_t& ctx,
                                                                             const std::string& endpoint,
                                                                             const SocketOptions& opts, LogFn log) {
  auto sock = make_socket(ctx, zmq::socket_type::sub, endpoint, opts);
  if (!sock.is_ok()) return sock.status();
  std::unique_ptr<ReconnectingSubscriber> r(new ReconnectingSubscriber());
  r->endpoint_ = endpoint;
  r->connecting_ = !opts.bind;
  r->log_ = std::move(log);
  r->sub_ = std::move(sock.value());
  // One inproc name per monitored socket in the process.
  static std::atomic<uint64_t> serial{0};
  r->monitor_ = monitor_socket(ctx, r->sub_, "inproc://fgmcal-sub-monitor-" + std::to_string(serial++),
                               kHandshakeFailedEvents | ZMQ_EVENT_HANDSHAKE_SUCCEEDED);
  return r;
}

ReconnectingSubscriber::~ReconnectingSubscriber() {
  stop_monitor(sub_, monitor_);  // before the socket closes (zmq_transport.h)
}

void ReconnectingSubscriber::read_monitor() {
  while (auto e = next_monitor_event(monitor_)) {
    std::string why;
    if (handshake_failure(*e, &why)) {
      ++failures_;
      if (!connecting_) {
        if (log_) log_("handshake with " + e->address + " failed: " + why);
        continue;
      }
      if (!retry_at_) {
        retry_at_ = std::chrono::steady_clock::now() + delay_;
        if (log_)
          log_("handshake with " + e->address + " failed: " + why + "; connecting again in " +
               std::to_string(delay_.count() / 1000.0).substr(0, 4) + " s");
        delay_ = std::min(kLongestRetry, delay_ * 2);
      }
    } else if (e->id == ZMQ_EVENT_HANDSHAKE_SUCCEEDED) {
      delay_ = kFirstRetry;
      retry_at_.reset();
    }
  }
}

void ReconnectingSubscriber::reconnect() {
  retry_at_.reset();
  try {
    sub_.disconnect(endpoint_);
  } catch (const zmq::error_t&) {
    // the failed session is gone already
  }
  try {
    sub_.connect(endpoint_);  // subscriptions belong to the socket and are kept
    ++reconnects_;
  } catch (const zmq::error_t& e) {
    if (log_) log_(endpoint_ + ": reconnect failed: " + e.what());
  }
}

RecvStatus ReconnectingSubscriber::recv(zmq::message_t& topic, zmq::message_t& payload, bool* has_topic,
                                        int timeout_ms) {
  read_monitor();
  if (retry_at_ && std::chrono::steady_clock::now() >= *retry_at_) reconnect();
  return recv_frame(sub_, topic, payload, has_topic, timeout_ms);
}

}  // namespace fgmcal::transport
