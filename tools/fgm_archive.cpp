// fgm-archive: a downstream subscriber of fgmcald that keeps every SslFrame
// (SSL and DSL) in SQLite and serves it over HAPI 3.3 with a live quicklook
// page (include/fgmcal/archive.h, include/fgmcal/hapi.h).
//
//   fgm-archive [--input EP] [--db PATH] [--http ADDRESS:PORT] [--keep-days N]
//   fgm-archive import --db PATH FILE.fgmrec...
//
// Two threads carry the live feed: the receiver moves each ZeroMQ message
// into a pending batch; the writer takes the batch at least every 200 ms,
// stores it in one transaction and commits, so a frame is queryable well
// within 1 s of leaving fgmcald, and kill -9 loses at most the open batch
// (WAL: the database always opens). SIGTERM/SIGINT: the receiver stops, the
// writer stores what is pending, commits and the program exits 0.
#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "fgm.pb.h"
#include "fgmcal/archive.h"
#include "fgmcal/archive_ingest.h"
#include "fgmcal/curve_client.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/hapi.h"
#include "fgmcal/host_port.h"
#include "fgmcal/iso_time.h"
#include "fgmcal/live_l2.h"
#include "fgmcal/message_feed.h"
#include "fgmcal/names.h"
#include "fgmcal/recording.h"
#include "fgmcal/version.h"
#include "fgmcal/zmq_transport.h"

namespace {

using Clock = std::chrono::steady_clock;
std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop.store(true);
}

// The programs' level names (fgmcal::kLogLevelNames); this program logs at
// 0 debug, 1 info, 2 warning, 3 error, and --log-level sets the lowest shown.
fgmcal::LogLevel g_level = fgmcal::LogLevel::kInfo;
constexpr fgmcal::LogLevel kLevels[] = {fgmcal::LogLevel::kDebug, fgmcal::LogLevel::kInfo, fgmcal::LogLevel::kWarn,
                                        fgmcal::LogLevel::kError};
#define log(level, fmt, ...)                                                                \
  do {                                                                                      \
    if (kLevels[level] >= g_level)                                                          \
      std::fprintf(stderr, "fgm-archive: %s: " fmt "\n",                                    \
                   fgmcal::kLogLevelNames.name(kLevels[level]) __VA_OPT__(, ) __VA_ARGS__); \
  } while (0)
unsigned long long ull(uint64_t v) {
  return v;
}

int run_import(const std::string& db, const std::vector<std::string>& files) {
  auto w = fgmcal::ArchiveWriter::open(db);
  if (!w.is_ok()) {
    log(3, "%s", w.status().message().c_str());
    return fgmcal::kExitRuntime;
  }
  themis::fgm::v1::SslFrame f;
  for (const std::string& path : files) {
    auto r = fgmcal::RecordingReader::open(path);
    if (!r.is_ok()) {
      log(3, "%s", r.status().message().c_str());
      return fgmcal::kExitRuntime;
    }
    if (r.value().kind() != fgmcal::RecordingKind::kSsl) {
      log(3,
          "%s: a raw recording; import takes SSL recordings (fgm-record --kind ssl, or fgmcal apply writing .fgmrec)",
          path.c_str());
      return fgmcal::kExitRuntime;
    }
    uint64_t frames = 0, stored = 0, bad = 0;
    themis::fgm::v1::SpinFit fit;
    fgmcal::RecordingFrame rf;
    bool open_tx = false;
    while (r.value().next(&rf)) {
      if (!open_tx) {
        if (auto st = w.value().begin(); !st.is_ok()) {
          log(3, "%s", st.message().c_str());
          return fgmcal::kExitRuntime;
        }
        open_tx = true;
      }
      ++frames;
      bool s = false;
      fgmcal::Status st = fgmcal::Status::ok();
      if (rf.topic.rfind("fgs/", 0) == 0) {  // a spin fit recorded from fgs/<probe>
        int n = 0;
        st = fit.ParseFromString(rf.payload) ? w.value().insert_spin_fit(fit, &n)
                                             : fgmcal::Status::invalid_argument("not a SpinFit");
        s = n > 0;
      } else {
        st = f.ParseFromString(rf.payload) ? w.value().insert(f, &s)
                                           : fgmcal::Status::invalid_argument("not an SslFrame");
      }
      if (!st.is_ok()) {
        if (bad++ == 0) log(2, "%s: record at byte %llu: %s", path.c_str(), ull(rf.offset), st.message().c_str());
        continue;
      }
      stored += s;
      if (frames % 2000 == 0) {
        if (auto c = w.value().commit(); !c.is_ok()) {
          log(3, "%s", c.message().c_str());
          return fgmcal::kExitRuntime;
        }
        open_tx = false;
      }
    }
    if (open_tx) {
      if (auto c = w.value().commit(); !c.is_ok()) {
        log(3, "%s", c.message().c_str());
        return fgmcal::kExitRuntime;
      }
    }
    if (r.value().torn_tail()) log(2, "%s", r.value().tail_message().c_str());
    std::printf("%s: %llu frames, %llu stored, %llu already in the archive, %llu refused\n", path.c_str(), ull(frames),
                ull(stored), ull(frames - stored - bad), ull(bad));
  }
  return fgmcal::kExitOk;
}

struct ArchiveArgs {
  std::string input = "tcp://127.0.0.1:7601", db = "fgm-archive.db", http = "127.0.0.1:7602", level = "info";
  std::string contact = "the operator of this fgm-archive (set --contact)", dygraphs = "/usr/share/javascript/dygraphs";
  double keep_days = 0, max_request_days = 31;
  int http_threads = 32, max_connections = 1024, max_per_peer = 256, header_timeout = 10, idle_timeout = 5;
  int write_timeout = 30, min_rate = 1024, max_stream = 3600;
  std::vector<std::string> files;  // import
  std::string import_db;
  std::string server_key, client_key;  // CURVE (curve_client.h)
  std::string l2_tree;                 // the daily L2 files (live_l2.h), served at /themis/
  double l2_interval = 600, l2_grace = 120;
};

CLI::App* add_flags(CLI::App& app, ArchiveArgs& a) {
  app.add_option("--input", a.input, "fgmcald output endpoint to subscribe to (SSL, DSL, GSE, GSM topics)");
  app.add_option("--db", a.db, "SQLite database (created when missing)");
  app.add_option("--http", a.http, "HAPI server and live page ADDRESS:PORT (loopback by default; 'off' = none)");
  app.add_option("--keep-days", a.keep_days,
                 "Delete frames older than this many days before each dataset's newest (0 = keep all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-request-days", a.max_request_days, "Longest time span of one HAPI data request (longer: 1408)")
      ->check(CLI::PositiveNumber);
  app.add_option("--http-threads", a.http_threads,
                 "HAPI data threads (each streaming response holds one while it writes; metadata has 4 of its own)")
      ->check(CLI::Range(1, 512));
  app.add_option("--http-max-connections", a.max_connections,
                 "Open HTTP connections in all; beyond: 503 with Retry-After (an idle or slow connection costs no "
                 "thread until its whole request has arrived)")
      ->check(CLI::Range(1, 65536));
  app.add_option("--http-max-per-peer", a.max_per_peer, "Open HTTP connections from one address; beyond: 503")
      ->check(CLI::Range(1, 65536));
  app.add_option("--http-header-timeout", a.header_timeout,
                 "Seconds for a whole request header from its first byte (else closed); headers over 16 KiB: 431")
      ->check(CLI::Range(1, 3600));
  app.add_option("--http-idle-timeout", a.idle_timeout, "Seconds an idle keep-alive connection is kept")
      ->check(CLI::Range(1, 3600));
  app.add_option("--http-write-timeout", a.write_timeout,
                 "Seconds a response may go without the client taking a byte (else the connection is closed)")
      ->check(CLI::Range(1, 3600));
  app.add_option("--http-min-rate", a.min_rate,
                 "Bytes/s a client must read over each --http-write-timeout window (slower: closed; 0 = none)")
      ->check(CLI::Range(0, 1 << 30));
  app.add_option("--http-max-stream-seconds", a.max_stream,
                 "Longest one response may take; a stream still running is cut (0 = none)")
      ->check(CLI::Range(0, 7 * 86400));
  app.add_option("--contact", a.contact, "Contact shown by /hapi/about");
  app.add_option("--l2-tree", a.l2_tree,
                 "The daily L2 tree ROOT (ROOT/thP/l2/fgm/YYYY/thP_l2_fgm_YYYYMMDD_v01.cdf): written live and served "
                 "read-only at /themis/");
  app.add_option("--server-key", a.server_key, "CURVE: the daemon's public key file (PREFIX.pub); with --client-key")
      ->check(CLI::ExistingFile);
  app.add_option("--client-key", a.client_key,
                 "CURVE: this client's key pair (PREFIX.key, mode 0600); a refused handshake is logged and retried")
      ->check(CLI::ExistingFile);
  app.add_option("--l2-interval", a.l2_interval, "Seconds between rewrites of a probe's current day's L2 file")
      ->check(CLI::PositiveNumber);
  app.add_option("--l2-grace", a.l2_grace,
                 "Seconds after a day's last frame (the probe being on a later day) before its final L2 file")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--dygraphs-dir", a.dygraphs, "Directory of dygraph.min.js (Debian libjs-dygraphs)");
  app.add_option("--log-level", a.level, fgmcal::kLogLevelNames.choices())
      ->check(CLI::IsMember(fgmcal::kLogLevelNames.names()));
  CLI::App* imp = app.add_subcommand("import", "Load SSL recordings (.fgmrec) into the archive; idempotent");
  imp->add_option("--db", a.import_db, "SQLite database (created when missing)")->required();
  imp->add_option("files", a.files, "SSL recordings")->required()->check(CLI::ExistingFile);
  return imp;
}

// The live daily L2 files (--l2-tree), or none.
std::unique_ptr<fgmcal::LiveL2Writer> start_l2(const ArchiveArgs& a, fgmcal::Status* st) {
  if (a.l2_tree.empty()) return nullptr;
  fgmcal::LiveL2Options o;
  o.db_path = a.db;
  o.root = a.l2_tree;
  o.generated_by = "fgm-archive " FGMCAL_VERSION;
  o.interval_s = a.l2_interval;
  o.grace_s = a.l2_grace;
  o.log = [](int level, const std::string& m) {
    if (level == 1)
      log(1, "%s", m.c_str());
    else
      log(2, "%s", m.c_str());
  };
  auto w = std::make_unique<fgmcal::LiveL2Writer>(std::move(o));
  *st = w->start();
  if (st->is_ok())
    log(1, "daily L2 files into %s (the current day every %g s; an ended day %g s after its last frame)",
        a.l2_tree.c_str(), a.l2_interval, a.l2_grace);
  return w;
}

std::string l2_summary(const fgmcal::LiveL2Writer* w) {
  if (!w) return "";
  const fgmcal::LiveL2Counts c = w->counts();
  std::string s = ", " + std::to_string(c.written) + " L2 files written (" + std::to_string(c.failed) + " failed";
  for (const auto& [probe, t] : c.last_write) s += ", " + probe + " last at " + fgmcal::format_iso_time(t);
  return s + ")";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fgm-archive: keep fgmcald's calibrated frames in SQLite and serve them over HAPI 3.3 with a live page"};
  ArchiveArgs a;
  CLI::App* imp = add_flags(app, a);
  FGMCAL_CLI_PARSE(app, argc, argv);
  g_level = *fgmcal::kLogLevelNames.parse(a.level);
  if (*imp) return run_import(a.import_db, a.files);

  std::string host;
  int port = 0;
  const bool serve = a.http != "off";
  if (serve && !fgmcal::parse_host_port(a.http, &host, &port)) {
    log(3, "--http '%s': not ADDRESS:PORT", a.http.c_str());
    return fgmcal::kExitUsage;
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  auto w = fgmcal::ArchiveWriter::open(a.db, [](const std::string& m) { log(1, "%s", m.c_str()); });
  if (!w.is_ok()) {
    log(3, "%s", w.status().message().c_str());
    return fgmcal::kExitRuntime;
  }
  zmq::context_t ctx(1);
  fgmcal::transport::SocketOptions so;
  so.hwm = 100000;
  if (auto st = fgmcal::transport::load_client_keys(a.server_key, a.client_key, &so); !st.is_ok()) {
    log(3, "%s", st.message().c_str());
    return fgmcal::kExitUsage;
  }
  auto sock = fgmcal::transport::ReconnectingSubscriber::open(
      ctx, a.input, so, [](const std::string& m) { log(2, "input: %s", m.c_str()); });
  if (!sock.is_ok()) {
    log(3, "%s", sock.status().message().c_str());
    return fgmcal::kExitRuntime;
  }
  fgmcal::HapiOptions ho;
  ho.db_path = a.db;
  ho.contact = a.contact;
  ho.max_request_s = a.max_request_days * 86400.0;
  ho.dygraphs_dir = a.dygraphs;
  ho.tree_root = a.l2_tree;
  ho.threads = a.http_threads;
  ho.max_connections = a.max_connections;
  ho.max_per_peer = a.max_per_peer;
  ho.header_timeout_s = a.header_timeout;
  ho.idle_timeout_s = a.idle_timeout;
  ho.write_timeout_s = a.write_timeout;
  ho.min_rate = a.min_rate;
  ho.max_stream_s = a.max_stream;
  ho.log = [](const std::string& m) { log(2, "%s", m.c_str()); };
  fgmcal::HapiServer hapi(ho);
  if (serve) {
    if (auto st = hapi.start(host, port); !st.is_ok()) {
      log(3, "%s", st.message().c_str());
      return fgmcal::kExitRuntime;
    }
    log(1, "HAPI server on http://%s:%d/hapi, live page on http://%s:%d/", host.c_str(), hapi.port(), host.c_str(),
        hapi.port());
  }
  fgmcal::Status l2_status = fgmcal::Status::ok();
  auto l2 = start_l2(a, &l2_status);
  if (!l2_status.is_ok()) {
    log(3, "%s", l2_status.message().c_str());
    return fgmcal::kExitRuntime;
  }
  log(1, "archiving %s into %s%s", a.input.c_str(), a.db.c_str(),
      a.keep_days > 0 ? (" keeping " + std::to_string(a.keep_days) + " days").c_str() : "");
  fgmcal::IngestCounts c;
  uint64_t received = 0;
  int rc = fgmcal::kExitOk;
  {
    fgmcal::transport::MessageFeed feed(*sock.value(), g_stop, "fgs/",
                                        [](const std::string& m) { log(3, "input: %s", m.c_str()); });
    fgmcal::ingest(w.value(), a.db, feed, a.keep_days, c, [](int level, const std::string& m) {
      if (level == 1)
        log(1, "%s", m.c_str());
      else if (level == 2)
        log(2, "%s", m.c_str());
      else
        log(3, "%s", m.c_str());
    });
    feed.join();
    received = feed.received();
  }
  if (l2) l2->stop();  // after ingest's last commit: the files hold every frame stored
  hapi.stop();
  log(1,
      "stopped: received %llu, stored %llu frames and %llu spin fits, %llu duplicates, %llu refused, %llu gaps, %llu "
      "pruned, %llu not stored (%llu refused batches), %llu CURVE handshakes refused%s",
      ull(received), ull(c.stored), ull(c.spin_fits), ull(c.duplicate), ull(c.bad), ull(c.gaps), ull(c.pruned),
      ull(c.unstored), ull(c.store_failures), ull(sock.value()->handshake_failures()), l2_summary(l2.get()).c_str());
  return rc;
}
