#include "fgmcal/curve_auth.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <toml++/toml.h>
#include <unistd.h>
#include <zmq.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <fstream>
#include <sstream>

namespace fgmcal {

Result<CurveKeyPair> generate_curve_keypair() {
  char pub[41], sec[41];
  if (zmq_curve_keypair(pub, sec) != 0) return Status::unavailable("zmq_curve_keypair failed (libzmq without CURVE?)");
  return CurveKeyPair{pub, sec};
}

namespace {

// Writes `text` to `path` as a new file of `mode`: a temporary name in the
// same directory (O_CREAT | O_EXCL | O_NOFOLLOW, so neither an existing file
// nor a planted link is used), every write checked, fsync, close, rename.
Status write_new_file(const std::string& path, const std::string& text, mode_t mode) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, mode);
  if (fd < 0) return Status::io_error(tmp + ": cannot create: " + std::strerror(errno));
  const auto fail = [&](const std::string& what) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    ::unlink(tmp.c_str());
    return Status::io_error(path + ": " + what + ": " + why);
  };
  // The umask may have narrowed the mode; the mode is the contract.
  if (::fchmod(fd, mode) != 0) return fail("cannot set its mode");
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return fail("write failed");
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) return fail("fsync failed");
  if (::close(fd) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    return Status::io_error(path + ": close failed: " + why);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    ::unlink(tmp.c_str());
    return Status::io_error(path + ": cannot rename " + tmp + " into place: " + why);
  }
  return Status::ok();
}

}  // namespace

Status write_curve_keypair(const CurveKeyPair& k, const std::string& prefix, bool overwrite) {
  const std::string key = prefix + ".key", pub = prefix + ".pub";
  struct stat st {};
  if (!overwrite) {
    for (const std::string& f : {key, pub}) {
      if (::lstat(f.c_str(), &st) == 0) {
        return Status::invalid_argument(f + ": exists" + (S_ISLNK(st.st_mode) ? " (a symbolic link)" : "") +
                                        "; not overwritten (--force replaces it)");
      }
    }
  }
  // A full disk (or a file-size limit) shows as a failed write, not a signal.
  std::signal(SIGXFSZ, SIG_IGN);
  const std::string key_text = "# fgmcald CURVE key pair: keep secret (mode 0600)\npublic = \"" + k.public_key +
                               "\"\nsecret = \"" + k.secret_key + "\"\n";
  if (Status s = write_new_file(key, key_text, 0600); !s.is_ok()) return s;
  if (Status s = write_new_file(pub, k.public_key + "\n", 0644); !s.is_ok()) {
    ::unlink(key.c_str());  // a pair or nothing
    return s;
  }
  return Status::ok();
}

Result<CurveKeyPair> load_curve_keypair(const std::string& path) {
  if (std::FILE* f = std::fopen(path.c_str(), "r")) {
    std::fclose(f);
  } else {
    return Status::io_error(path + ": cannot open: " + std::strerror(errno) +
                            (errno == EACCES ? " (under the shipped unit the key is read as a systemd credential: "
                                               "key_file = \"server.key\", README \"Security\")"
                                             : ""));
  }
  try {
    const toml::table t = toml::parse_file(path);
    CurveKeyPair k{t["public"].value_or(std::string()), t["secret"].value_or(std::string())};
    if (k.public_key.size() != 40 || k.secret_key.size() != 40) {
      return Status::parse_error(path + ": public and secret must be 40-character Z85 keys");
    }
    uint8_t bin[32];
    if (!zmq_z85_decode(bin, k.public_key.c_str()) || !zmq_z85_decode(bin, k.secret_key.c_str())) {
      return Status::parse_error(path + ": a key is not valid Z85");
    }
    return k;
  } catch (const toml::parse_error& e) {
    return Status::parse_error(path + ":" + std::to_string(e.source().begin.line) + ": " +
                               std::string(e.description()));
  }
}

Result<KeyList> read_key_list(const std::string& path) {
  std::ifstream f(path);
  if (!f) return Status::io_error(path + ": cannot open key list: " + std::strerror(errno));
  KeyList out;
  std::string line;
  size_t n = 0;
  while (std::getline(f, line)) {
    ++n;
    // A UTF-8 byte-order mark, which some editors write at the start of a text file.
    if (n == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    const size_t b = line.find_first_not_of(" \t");
    if (b == std::string::npos || line[b] == '#') continue;
    line = line.substr(b);
    uint8_t bin[32];
    if (line.size() != 40 || !zmq_z85_decode(bin, line.c_str())) {
      out.errors.push_back(path + ":" + std::to_string(n) + ": not a 40-character Z85 public key");
      continue;
    }
    out.keys.insert(line);
  }
  if (f.bad()) return Status::io_error(path + ": read error after line " + std::to_string(n));
  return out;
}

Result<std::set<std::string>> load_allowed_keys(const std::string& path) {
  auto l = read_key_list(path);
  if (!l.is_ok()) return l.status();
  if (!l.value().errors.empty()) return Status::parse_error(l.value().errors.front());
  return std::move(l.value().keys);
}

ZapHandler::ZapHandler(zmq::context_t& ctx, std::vector<Domain> lists, Counters counters, LogFn log)
    : ctx_(ctx), counters_(counters), log_(std::move(log)) {
  for (Domain& d : lists) {
    auto l = std::make_unique<List>();
    l->domain = std::move(d.domain);
    l->file = std::move(d.file);
    lists_.push_back(std::move(l));
  }
}

ZapHandler::~ZapHandler() {
  stop();
}

Status ZapHandler::start() {
  for (auto& lp : lists_) {
    List& l = *lp;
    // The signature first, then the strict load: a change in between is seen.
    watcher_.add(
        l.file, [this, &l] { return reload(l); },
        [this, &l](bool ok, bool, const std::string& m) {
          if (!ok) counters_.list_errors.fetch_add(1, std::memory_order_relaxed);
          if (!log_) return;
          if (ok) return log_(m);
          const auto cur = l.allowed.get();
          struct stat st {};
          log_(m + ": keeping the last list of " + std::to_string(cur ? cur->size() : 0) + " keys" +
               (::stat(l.file.c_str(), &st) != 0 ? " (deleting the file does not revoke)" : ""));
        },
        false);
    auto keys = load_allowed_keys(l.file);
    if (!keys.is_ok()) return keys.status();
    l.allowed.set(std::make_shared<const std::set<std::string>>(std::move(keys.value())));
  }
  try {
    watcher_.start();  // (std::system_error without a thread to be had)
    sock_ = zmq::socket_t(ctx_, zmq::socket_type::rep);
    sock_.set(zmq::sockopt::linger, 0);
    sock_.bind("inproc://zeromq.zap.01");  // the ZAP endpoint libzmq asks
    thread_ = std::thread([this] {
      try {
        run();
      } catch (const std::exception& e) {  // no authentication answers from here on: every handshake fails
        if (log_) log_(std::string("ZAP handler stopped: ") + e.what() + "; CURVE clients are refused");
      }
    });
  } catch (const std::exception& e) {
    return Status::unavailable(std::string("ZAP handler: ") + e.what());
  }
  return Status::ok();
}

const std::atomic<uint64_t>* ZapHandler::revocations(const std::string& domain) const {
  for (const auto& l : lists_)
    if (l->domain == domain) return &l->revoked;
  return nullptr;
}

void ZapHandler::stop() {
  watcher_.stop();
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  if (sock_) sock_.close();
}

// The watcher's load: called once per change that has stayed the same for
// kListSettle. A missing or unreadable list keeps the one in force.
Result<std::string> ZapHandler::reload(List& l) {
  struct stat st {};
  if (::stat(l.file.c_str(), &st) != 0)
    return Status::io_error(l.file + ": cannot stat (" + std::strerror(errno) + ")");
  auto list = read_key_list(l.file);
  if (!list.is_ok()) return list.status();
  const auto old = l.allowed.get();
  size_t removed = 0;
  if (old)
    for (const std::string& k : *old) removed += list.value().keys.count(k) == 0;
  auto keys = std::make_shared<const std::set<std::string>>(std::move(list.value().keys));
  const size_t n = keys->size();
  l.allowed.set(std::move(keys));
  if (removed) {
    // release: the socket's owner reads the new generation and cuts its
    // connections; the handshakes that follow see the new list (set above).
    l.revoked.fetch_add(1, std::memory_order_release);
    if (log_)
      log_(l.file + ": " + std::to_string(removed) + " keys removed: cutting the open connections of " + l.domain);
  }
  for (const std::string& e : list.value().errors) {
    counters_.list_errors.fetch_add(1, std::memory_order_relaxed);
    if (log_) log_(e + ": line skipped");
  }
  const size_t bad = list.value().errors.size();
  return l.file + ": key list reloaded: " + std::to_string(n) + " keys" +
         (bad == 0 ? "" : ", " + std::to_string(bad) + " bad lines skipped");
}

// A key not in the list in force is looked for in the file as it is now: a
// change that only adds keys admits them at once (a new client does not wait
// for kListSettle; nothing is cut by it), one that also loses keys waits for
// the watcher. The list in force is the watcher's to replace.
bool ZapHandler::added_at_once(const List& l, const std::string& key) const {
  const auto now = read_key_list(l.file);
  if (!now.is_ok() || now.value().keys.count(key) == 0) return false;
  if (const auto cur = l.allowed.get())
    for (const std::string& k : *cur)
      if (now.value().keys.count(k) == 0) return false;
  return true;
}

void ZapHandler::run() {
  while (!stop_.load()) {
    zmq::pollitem_t it{sock_.handle(), 0, ZMQ_POLLIN, 0};
    if (zmq::poll(&it, 1, std::chrono::milliseconds(100)) == 0) continue;
    std::vector<zmq::message_t> req;
    zmq::message_t m;
    do {
      if (!sock_.recv(m)) break;
      const bool more = m.more();
      req.push_back(std::move(m));
      if (!more) break;
    } while (true);
    // Request: version, request id, domain, address, identity, mechanism, credentials...
    const std::string domain = req.size() > 2 ? req[2].to_string() : "";
    List* list = nullptr;
    for (auto& l : lists_)
      if (l->domain == domain) list = l.get();
    bool ok = false;
    std::string why = "unknown client key";
    if (!list) {
      why = "no allow-list for this socket";
    } else if (req.size() >= 7 && req[5].to_string() == "CURVE" && req[6].size() == 32) {
      // A list replaced by a rename judges this handshake already (an in-place
      // change waits for kListSettle).
      watcher_.poll_once();
      char z85[41];
      zmq_z85_encode(z85, req[6].data<uint8_t>(), 32);
      const auto allowed = list->allowed.get();  // the list in force
      ok = (allowed && allowed->count(z85) > 0) || added_at_once(*list, z85);
    } else {
      why = "CURVE required";
    }
    if (!ok) counters_.denied.fetch_add(1, std::memory_order_relaxed);
    const std::string version = req.size() > 0 ? req[0].to_string() : "1.0";
    const std::string id = req.size() > 1 ? req[1].to_string() : "";
    sock_.send(zmq::buffer(version), zmq::send_flags::sndmore);
    sock_.send(zmq::buffer(id), zmq::send_flags::sndmore);
    sock_.send(zmq::buffer(std::string(ok ? "200" : "400")), zmq::send_flags::sndmore);
    sock_.send(zmq::buffer(ok ? std::string("OK") : why), zmq::send_flags::sndmore);
    sock_.send(zmq::buffer(std::string(ok ? "client" : "")), zmq::send_flags::sndmore);
    sock_.send(zmq::buffer(std::string()), zmq::send_flags::none);
  }
}

}  // namespace fgmcal
