// CURVE keys and the ZAP allow-list handler.
//
// Key files are TOML: public = "<40 Z85 chars>", secret = "<40 Z85 chars>"
// (fgmcald keygen writes them, mode 0600). The ZAP handler answers libzmq's
// authentication requests for CURVE sockets in its context: a client whose
// public key is in the allowed-clients file (one Z85 key a line, '#'
// comments; re-read when it changes) is accepted, any other refused and
// counted. Without a handler libzmq would accept every CURVE client.
// Thread-safety: one ZapHandler thread; start/stop from the owner.
#pragma once

#include <atomic>
#include <set>
#include <string>
#include <thread>
#include <zmq.hpp>

#include "fgmcal/daemon_counters.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct CurveKeyPair {
  std::string public_key;  // Z85, 40 characters
  std::string secret_key;
};

// Generates a key pair (zmq_curve_keypair).
Result<CurveKeyPair> generate_curve_keypair();
// Writes PREFIX.key (public+secret, 0600) and PREFIX.pub (public).
Status write_curve_keypair(const CurveKeyPair& k, const std::string& prefix);
Result<CurveKeyPair> load_curve_keypair(const std::string& path);
// Reads an allowed-clients file; error names the line of a malformed key.
Result<std::set<std::string>> load_allowed_keys(const std::string& path);

class ZapHandler {
 public:
  ZapHandler(zmq::context_t& ctx, std::string allowed_file, DaemonCounters& counters);
  ~ZapHandler();
  Status start();
  void stop();

 private:
  void run();
  zmq::context_t& ctx_;
  std::string file_;
  DaemonCounters& counters_;
  zmq::socket_t sock_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::set<std::string> allowed_;
  int64_t mtime_ns_ = -1;
};

}  // namespace fgmcal
