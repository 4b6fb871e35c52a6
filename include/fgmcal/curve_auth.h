// CURVE keys and the ZAP allow-list handler.
//
// Key files are TOML: public = "<40 Z85 chars>", secret = "<40 Z85 chars>"
// (fgmcald keygen writes them, mode 0600 from creation). The ZAP handler
// answers libzmq's authentication requests for the CURVE server sockets in
// its context; each socket has its own ZAP domain and its own allow-list file
// (one Z85 key a line, '#' comments), so a key allowed to subscribe cannot
// publish. A client whose key is in its socket's list is accepted, any other
// refused and counted. Without a handler libzmq would accept every CURVE client.
// Lists are re-read when they change, by the one reload mechanism
// (ReloadWatcher, reload_watcher.h, on its own thread, and polled before
// each handshake): a list replaced by a rename (a new inode), or one that
// only adds keys (a handshake's key not in force is looked for in the file
// as it is), takes effect at once; one written in place that loses keys once
// it has stayed the same for kListSettle (200 ms), so the empty file that
// `echo KEY > list` or an editor leaves for a moment cuts nobody; until then
// handshakes are judged by the list in force (a Registry, registry.h).
// A malformed line is skipped, logged with file:line and counted, the rest
// takes effect, so a revocation written together with a typo still revokes;
// a list that disappears or cannot be read keeps the last one (logged and
// counted once per change: deleting the file does not revoke).
// Thread-safety: one ZapHandler thread and its watcher's; start/stop from the owner.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "fgmcal/registry.h"
#include "fgmcal/reload_watcher.h"
#include "fgmcal/status.h"

namespace fgmcal {

// The ZAP domains of fgmcald's two CURVE server sockets.
inline constexpr const char* kZapDomainInput = "fgmcald-input";
inline constexpr const char* kZapDomainOutput = "fgmcald-output";
// How long a changed list must stay unchanged before it is applied (the watcher's stability window).
inline constexpr std::chrono::milliseconds kListSettle{200};

struct CurveKeyPair {
  std::string public_key;  // Z85, 40 characters
  std::string secret_key;
};

// Generates a key pair (zmq_curve_keypair).
Result<CurveKeyPair> generate_curve_keypair();
// Writes PREFIX.key (public+secret) and PREFIX.pub (public). Each file is
// created under a temporary name in the same directory with its final mode
// (0600 for the key, 0644 for .pub; O_EXCL, no symlink followed), written,
// fsync'ed, closed and renamed into place, every step checked: on any
// failure nothing is left under PREFIX.key/.pub and the error says why. An
// existing PREFIX.key or PREFIX.pub (a symlink included) is refused unless
// `overwrite`; the rename then replaces the name itself, never a link's target.
Status write_curve_keypair(const CurveKeyPair& k, const std::string& prefix, bool overwrite = false);
Result<CurveKeyPair> load_curve_keypair(const std::string& path);

// An allow-list file: the keys of its well-formed lines and, for each other
// non-comment line, "file:line: why". An I/O error if it cannot be read.
struct KeyList {
  std::set<std::string> keys;
  std::vector<std::string> errors;
};
Result<KeyList> read_key_list(const std::string& path);
// Strict (start-up): the first malformed line is an error naming file:line.
Result<std::set<std::string>> load_allowed_keys(const std::string& path);

class ZapHandler {
 public:
  // One allow-list per ZAP domain (SocketOptions::zap_domain).
  struct Domain {
    std::string domain, file;
  };
  using LogFn = std::function<void(const std::string&)>;
  // Where refusals and allow-list problems are counted: the caller's counters
  // (the transport knows no counter table), which must outlive the handler.
  struct Counters {
    std::atomic<uint64_t>& denied;
    std::atomic<uint64_t>& list_errors;
  };
  ZapHandler(zmq::context_t& ctx, std::vector<Domain> lists, Counters counters, LogFn log);
  ~ZapHandler();
  // Loads every list strictly (a malformed line stops start-up) and binds the ZAP endpoint.
  Status start();
  void stop();
  // Advances each time `domain`'s list loses a key (taken by the watcher,
  // without waiting for a handshake): the owner of that socket then cuts
  // its open connections. nullptr for an unknown domain. Any thread.
  const std::atomic<uint64_t>* revocations(const std::string& domain) const;

 private:
  struct List {
    std::string domain, file;
    Registry<const std::set<std::string>> allowed;  // set by the watcher, read by the handler
    std::atomic<uint64_t> revoked{0};
  };
  void run();
  Result<std::string> reload(List& l);
  bool added_at_once(const List& l, const std::string& key) const;

  zmq::context_t& ctx_;
  Counters counters_;
  LogFn log_;
  zmq::socket_t sock_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  // Fixed at construction (their addresses are the watcher's and the owners').
  std::vector<std::unique_ptr<List>> lists_;
  // Polls every 100 ms (50 while a change settles); declared last, stopped first.
  ReloadWatcher watcher_{100, kListSettle};
};

}  // namespace fgmcal
