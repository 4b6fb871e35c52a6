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
#include <mutex>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "fgm.pb.h"
#include "fgmcal/archive.h"
#include "fgmcal/curve_client.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/hapi.h"
#include "fgmcal/host_port.h"
#include "fgmcal/message_feed.h"
#include "fgmcal/names.h"
#include "fgmcal/recording.h"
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

// What the live feed did; logged every 10 s and at exit.
struct Counts {
  uint64_t stored = 0, duplicate = 0, bad = 0, gaps = 0, commits = 0, pruned = 0, spin_fits = 0;
};

// One batch off the input: frames, and spin fits (topics fgs/<probe>).
// Frames in `main`, spin fits ("fgs/<probe>") in `side`.
using Batch = fgmcal::transport::MessageBatch;

// Per dataset topic: the last sequence seen, for gap detection (one source
// per topic, as fgmcald publishes).
struct SequenceState {
  uint64_t last = 0;
  bool seen = false;
};

// Stores one batch of payloads in one transaction. Bad payloads are counted
// and logged (the first of each 10 s), never stop the batch.
// A refused message: counted, logged (the first of each 10 s).
void refused(const fgmcal::Status& st, Counts& c, Clock::time_point* last_bad_log) {
  ++c.bad;
  if (Clock::now() - *last_bad_log > std::chrono::seconds(10)) {
    log(2, "input: frame refused: %s (counted; repeats within 10 s not logged)", st.message().c_str());
    *last_bad_log = Clock::now();
  }
}

// The batch's spin fits, each into its fgs datasets.
void store_fits(fgmcal::ArchiveWriter& w, std::vector<zmq::message_t>& fits, Counts& c,
                Clock::time_point* last_bad_log) {
  themis::fgm::v1::SpinFit fit;
  for (zmq::message_t& m : fits) {
    int stored = 0;
    const fgmcal::Status st =
        fit.ParseFromArray(m.data(), static_cast<int>(m.size()))
            ? w.insert_spin_fit(fit, &stored)
            : fgmcal::Status::invalid_argument("a message on an fgs/ topic that is not a SpinFit");
    if (!st.is_ok()) {
      refused(st, c, last_bad_log);
      continue;
    }
    if (stored) ++c.spin_fits;
  }
  fits.clear();
}

fgmcal::Status store_batch(fgmcal::ArchiveWriter& w, Batch& b, themis::fgm::v1::SslFrame& f,
                           std::map<std::string, SequenceState>& seqs, Counts& c, Clock::time_point* last_bad_log) {
  if (b.empty()) return fgmcal::Status::ok();
  if (auto st = w.begin(); !st.is_ok()) return st;
  store_fits(w, b.side, c, last_bad_log);
  std::vector<zmq::message_t>& batch = b.main;
  for (zmq::message_t& m : batch) {
    bool stored = false;
    fgmcal::Status st = f.ParseFromArray(m.data(), static_cast<int>(m.size()))
                            ? w.insert(f, &stored)
                            : fgmcal::Status::invalid_argument("a message that is not an SslFrame (" +
                                                               std::to_string(m.size()) + " bytes)");
    if (!st.is_ok()) {
      refused(st, c, last_bad_log);
      continue;
    }
    stored ? ++c.stored : ++c.duplicate;
    const std::string ds = fgmcal::dataset_name(f.probe(), f.datatype(), f.coordinates());
    SequenceState& s = seqs[ds];
    if (s.seen && f.sequence() != s.last + 1 && f.sequence() > s.last) {
      ++c.gaps;
      if (auto g = w.add_gap(ds, s.last, f.sequence(), f.start_time()); !g.is_ok()) return g;
    }
    s.last = f.sequence();
    s.seen = true;
  }
  batch.clear();
  ++c.commits;
  return w.commit();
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
  int http_threads = 32;
  std::vector<std::string> files;  // import
  std::string import_db;
  std::string server_key, client_key;  // CURVE (curve_client.h)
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
  app.add_option("--http-threads", a.http_threads, "HTTP request threads (each streaming response holds one)")
      ->check(CLI::Range(4, 512));
  app.add_option("--contact", a.contact, "Contact shown by /hapi/about");
  app.add_option("--server-key", a.server_key, "CURVE: the daemon's public key file (PREFIX.pub); with --client-key")
      ->check(CLI::ExistingFile);
  app.add_option("--client-key", a.client_key,
                 "CURVE: this client's key pair (PREFIX.key, mode 0600); a refused handshake is logged and retried")
      ->check(CLI::ExistingFile);
  app.add_option("--dygraphs-dir", a.dygraphs, "Directory of dygraph.min.js (Debian libjs-dygraphs)");
  app.add_option("--log-level", a.level, fgmcal::kLogLevelNames.choices())
      ->check(CLI::IsMember(fgmcal::kLogLevelNames.names()));
  CLI::App* imp = app.add_subcommand("import", "Load SSL recordings (.fgmrec) into the archive; idempotent");
  imp->add_option("--db", a.import_db, "SQLite database (created when missing)")->required();
  imp->add_option("files", a.files, "SSL recordings")->required()->check(CLI::ExistingFile);
  return imp;
}

// Retention between batches: small deletes (2000 frames per dataset), so it
// never holds ingest up for long. A failure is logged and retried next time.
void prune_step(fgmcal::ArchiveWriter& w, double keep_days, Counts& c) {
  if (auto st = w.begin(); !st.is_ok()) {
    log(2, "retention: %s", st.message().c_str());
    return;
  }
  auto gone = w.prune(keep_days * 86400.0, 2000);
  if (gone.is_ok()) c.pruned += gone.value();
  if (auto st = gone.is_ok() ? w.commit() : gone.status(); !st.is_ok()) log(2, "retention: %s", st.message().c_str());
}

// Stores batches until the input ends or a store fails; returns the exit code.
int ingest(fgmcal::ArchiveWriter& w, fgmcal::transport::MessageFeed& feed, double keep_days, Counts& c) {
  themis::fgm::v1::SslFrame frame;
  std::map<std::string, SequenceState> seqs;
  Batch batch;
  auto last_bad_log = Clock::now() - std::chrono::hours(1);
  auto last_prune = Clock::now(), last_report = Clock::now();
  while (true) {
    const bool more = feed.take(batch);
    if (auto st = store_batch(w, batch, frame, seqs, c, &last_bad_log); !st.is_ok()) {
      log(3, "%s", st.message().c_str());
      g_stop.store(true);
      return fgmcal::kExitRuntime;
    }
    if (keep_days > 0 && Clock::now() - last_prune > std::chrono::seconds(1)) {
      last_prune = Clock::now();
      prune_step(w, keep_days, c);
    }
    if (Clock::now() - last_report > std::chrono::seconds(10)) {
      last_report = Clock::now();
      log(1, "stored %llu frames, %llu duplicates, %llu refused, %llu gaps, %llu pruned", ull(c.stored),
          ull(c.duplicate), ull(c.bad), ull(c.gaps), ull(c.pruned));
    }
    if (!more) return fgmcal::kExitOk;
  }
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

  auto w = fgmcal::ArchiveWriter::open(a.db);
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
  ho.threads = a.http_threads;
  fgmcal::HapiServer hapi(ho);
  if (serve) {
    if (auto st = hapi.start(host, port); !st.is_ok()) {
      log(3, "%s", st.message().c_str());
      return fgmcal::kExitRuntime;
    }
    log(1, "HAPI server on http://%s:%d/hapi, live page on http://%s:%d/", host.c_str(), hapi.port(), host.c_str(),
        hapi.port());
  }
  log(1, "archiving %s into %s%s", a.input.c_str(), a.db.c_str(),
      a.keep_days > 0 ? (" keeping " + std::to_string(a.keep_days) + " days").c_str() : "");
  Counts c;
  uint64_t received = 0;
  int rc = fgmcal::kExitOk;
  {
    fgmcal::transport::MessageFeed feed(*sock.value(), g_stop, "fgs/",
                                        [](const std::string& m) { log(3, "input: %s", m.c_str()); });
    rc = ingest(w.value(), feed, a.keep_days, c);
    feed.join();
    received = feed.received();
  }
  hapi.stop();
  log(1,
      "stopped: received %llu, stored %llu frames and %llu spin fits, %llu duplicates, %llu refused, %llu gaps, %llu "
      "pruned, %llu CURVE handshakes refused",
      ull(received), ull(c.stored), ull(c.spin_fits), ull(c.duplicate), ull(c.bad), ull(c.gaps), ull(c.pruned),
      ull(sock.value()->handshake_failures()));
  return rc;
}
