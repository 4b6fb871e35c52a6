#include "fgmcal/curve_auth.h"

#include <sys/stat.h>
#include <toml++/toml.h>
#include <zmq.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace fgmcal {

Result<CurveKeyPair> generate_curve_keypair() {
  char pub[41], sec[41];
  if (zmq_curve_keypair(pub, sec) != 0) return Status::unavailable("zmq_curve_keypair failed (libzmq without CURVE?)");
  return CurveKeyPair{pub, sec};
}

Status write_curve_keypair(const CurveKeyPair& k, const std::string& prefix) {
  const std::string key = prefix + ".key", pub = prefix + ".pub";
  {
    std::ofstream f(key, std::ios::trunc);
    f << "# fgmcald CURVE key pair: keep secret (mode 0600)\npublic = \"" << k.public_key << "\"\nsecret = \""
      << k.secret_key << "\"\n";
    if (!f) return Status::io_error(key + ": cannot write");
  }
  ::chmod(key.c_str(), 0600);
  std::ofstream p(pub, std::ios::trunc);
  p << k.public_key << "\n";
  if (!p) return Status::io_error(pub + ": cannot write");
  return Status::ok();
}

Result<CurveKeyPair> load_curve_keypair(const std::string& path) {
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

Result<std::set<std::string>> load_allowed_keys(const std::string& path) {
  std::ifstream f(path);
  if (!f) return Status::io_error(path + ": cannot open allowed-clients file: " + std::strerror(errno));
  std::set<std::string> keys;
  std::string line;
  size_t n = 0;
  while (std::getline(f, line)) {
    ++n;
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    size_t b = line.find_first_not_of(" \t");
    if (b == std::string::npos || line[b] == '#') continue;
    line = line.substr(b);
    uint8_t bin[32];
    if (line.size() != 40 || !zmq_z85_decode(bin, line.c_str())) {
      return Status::parse_error(path + ":" + std::to_string(n) + ": not a 40-character Z85 public key");
    }
    keys.insert(line);
  }
  return keys;
}

ZapHandler::ZapHandler(zmq::context_t& ctx, std::string allowed_file, DaemonCounters& counters)
    : ctx_(ctx), file_(std::move(allowed_file)), counters_(counters) {}

ZapHandler::~ZapHandler() {
  stop();
}

Status ZapHandler::start() {
  auto keys = load_allowed_keys(file_);
  if (!keys.is_ok()) return keys.status();
  allowed_ = std::move(keys.value());
  struct stat st {};
  if (::stat(file_.c_str(), &st) == 0) mtime_ns_ = st.st_mtim.tv_sec * 1000000000LL + st.st_mtim.tv_nsec;
  try {
    sock_ = zmq::socket_t(ctx_, zmq::socket_type::rep);
    sock_.set(zmq::sockopt::linger, 0);
    sock_.bind("inproc://zeromq.zap.01");  // the ZAP endpoint libzmq asks
  } catch (const zmq::error_t& e) {
    return Status::unavailable(std::string("ZAP handler: ") + e.what());
  }
  thread_ = std::thread([this] { run(); });
  return Status::ok();
}

void ZapHandler::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  if (sock_) sock_.close();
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
    struct stat st {};
    if (::stat(file_.c_str(), &st) == 0) {
      const int64_t mt = st.st_mtim.tv_sec * 1000000000LL + st.st_mtim.tv_nsec;
      if (mt != mtime_ns_) {  // key rotation without a restart
        auto keys = load_allowed_keys(file_);
        if (keys.is_ok()) allowed_ = std::move(keys.value());
        mtime_ns_ = mt;
      }
    }
    bool ok = false;
    std::string why = "unknown client key";
    if (req.size() >= 7 && req[5].to_string() == "CURVE" && req[6].size() == 32) {
      char z85[41];
      zmq_z85_encode(z85, req[6].data<uint8_t>(), 32);
      ok = allowed_.count(z85) > 0;
    } else {
      why = "CURVE required";
    }
    if (!ok) counters_.auth_denied.fetch_add(1, std::memory_order_relaxed);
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
