// fgm-archive's live ingest (archive_ingest.h): batches stored in one
// transaction each, a database that refuses writes survived, retention.
#include "fgmcal/archive_ingest.h"

#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <map>

#include "fgm.pb.h"

namespace fgmcal {
namespace {

using Clock = std::chrono::steady_clock;
using Batch = transport::MessageBatch;

// The logger of the ingest running (one a process), for the helpers below.
const IngestLog* g_log = nullptr;

[[gnu::format(printf, 2, 3)]] void log(int level, const char* fmt, ...) {
  if (!g_log || !*g_log) return;
  char buf[1024];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  (*g_log)(level, buf);
}

unsigned long long ull(uint64_t v) {
  return v;
}

// Per dataset topic: the last sequence seen, for gap detection (one source
// per topic, as fgmcald publishes).
struct SequenceState {
  uint64_t last = 0;
  bool seen = false;
};

// Stores one batch of payloads in one transaction. Bad payloads are counted
// and logged (the first of each 10 s), never stop the batch.
// A refused message: counted, logged (the first of each 10 s).
void refused(const Status& st, IngestCounts& c, Clock::time_point* last_bad_log) {
  ++c.bad;
  if (Clock::now() - *last_bad_log > std::chrono::seconds(10)) {
    log(2, "input: frame refused: %s (counted; repeats within 10 s not logged)", st.message().c_str());
    *last_bad_log = Clock::now();
  }
}

// The batch's spin fits, each into its fgs datasets.
void store_fits(ArchiveWriter& w, std::vector<zmq::message_t>& fits, IngestCounts& c, Clock::time_point* last_bad_log) {
  themis::fgm::v1::SpinFit fit;
  for (zmq::message_t& m : fits) {
    int stored = 0;
    const Status st = fit.ParseFromArray(m.data(), static_cast<int>(m.size()))
                          ? w.insert_spin_fit(fit, &stored)
                          : Status::invalid_argument("a message on an fgs/ topic that is not a SpinFit");
    if (!st.is_ok()) {
      refused(st, c, last_bad_log);
      continue;
    }
    if (stored) ++c.spin_fits;
  }
}

Status store_batch(ArchiveWriter& w, Batch& b, themis::fgm::v1::SslFrame& f, std::map<std::string, SequenceState>& seqs,
                   IngestCounts& c, Clock::time_point* last_bad_log) {
  if (b.empty()) return Status::ok();
  if (auto st = w.begin(); !st.is_ok()) return st;
  store_fits(w, b.side, c, last_bad_log);
  std::vector<zmq::message_t>& batch = b.main;
  for (zmq::message_t& m : batch) {
    bool stored = false;
    Status st =
        f.ParseFromArray(m.data(), static_cast<int>(m.size()))
            ? w.insert(f, &stored)
            : Status::invalid_argument("a message that is not an SslFrame (" + std::to_string(m.size()) + " bytes)");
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
  ++c.commits;
  if (auto st = w.commit(); !st.is_ok()) return st;
  batch.clear();
  b.side.clear();
  return Status::ok();
}

// When the database refuses writes (a full disk, a read-only remount, an I/O
// error) the archive keeps running and serving what is stored: the batch is
// rolled back and kept, with what arrives meanwhile, up to kBacklog messages
// (older ones beyond are dropped and counted), and tried again every second,
// so storing resumes by itself once the database takes writes again. A
// database file removed or replaced under the archive is noticed at the next
// batch: a new one is opened at the path (what the old file held went with it).
class Storage {
 public:
  static constexpr size_t kBacklog = 100000;
  Storage(ArchiveWriter& w, std::string db) : w_(w), db_(std::move(db)) {}

  // Stores `batch` (with any backlog); on a refusal keeps it. `last`: the
  // input has ended, nothing will be tried again.
  void store(Batch& batch, std::map<std::string, SequenceState>& seqs, IngestCounts& c, Clock::time_point* last_bad_log,
             bool last) {
    themis::fgm::v1::SslFrame frame;
    append(backlog_, batch);
    const auto now = Clock::now();
    if (stalled_ && now < retry_at_ && !last) return;
    if (w_.file_replaced()) reopen();
    const IngestCounts before = c;
    const Status st = store_batch(w_, backlog_, frame, seqs, c, last_bad_log);
    if (st.is_ok()) {
      if (stalled_)
        log(1, "storing again after %.1f s (%llu frames dropped meanwhile)",
            std::chrono::duration<double>(now - since_).count(), ull(c.unstored - unstored_at_stall_));
      stalled_ = false;
      return;
    }
    c = before;
    w_.abandon();
    ++c.store_failures;
    if (!stalled_) {
      since_ = now;
      unstored_at_stall_ = c.unstored;
    }
    if (!stalled_ || now - last_log_ > std::chrono::seconds(10)) {
      last_log_ = now;
      log(3,
          "cannot store %zu frames: %s; keeping up to %zu in memory and trying again every second (HAPI serves "
          "what is stored; repeats within 10 s not logged)",
          backlog_.main.size() + backlog_.side.size(), st.message().c_str(), kBacklog);
    }
    stalled_ = true;
    retry_at_ = now + std::chrono::seconds(1);
    trim(c);
    if (last) {
      c.unstored += backlog_.main.size() + backlog_.side.size();
      if (!backlog_.empty()) log(3, "stopping with %llu frames not stored", ull(c.unstored));
    }
  }

 private:
  static void append(Batch& to, Batch& from) {
    for (zmq::message_t& m : from.main) to.main.push_back(std::move(m));
    for (zmq::message_t& m : from.side) to.side.push_back(std::move(m));
    from.main.clear();
    from.side.clear();
  }
  void trim(IngestCounts& c) {
    for (auto* v : {&backlog_.main, &backlog_.side}) {
      if (v->size() <= kBacklog) continue;
      const size_t drop = v->size() - kBacklog;
      v->erase(v->begin(), v->begin() + static_cast<ptrdiff_t>(drop));
      c.unstored += drop;
    }
  }
  void reopen() {
    log(3,
        "%s: the database file was removed or replaced under fgm-archive: opening a new one there (what the old "
        "file held is gone with it)",
        db_.c_str());
    auto fresh = ArchiveWriter::open(db_);
    if (!fresh.is_ok()) {
      log(3, "%s", fresh.status().message().c_str());
      return;
    }
    w_ = std::move(fresh.value());
  }

  ArchiveWriter& w_;
  const std::string db_;
  Batch backlog_;
  bool stalled_ = false;
  Clock::time_point since_, retry_at_, last_log_;
  uint64_t unstored_at_stall_ = 0;
};

// Retention between batches: small deletes (2000 frames per dataset), so it
// never holds ingest up for long. A failure is logged and retried next time.
void prune_step(ArchiveWriter& w, double keep_days, IngestCounts& c) {
  if (auto st = w.begin(); !st.is_ok()) {
    log(2, "retention: %s", st.message().c_str());
    return;
  }
  auto gone = w.prune(keep_days * 86400.0, 2000);
  if (gone.is_ok()) c.pruned += gone.value();
  if (auto st = gone.is_ok() ? w.commit() : gone.status(); !st.is_ok()) log(2, "retention: %s", st.message().c_str());
}

// Stores batches until the input ends (Storage: a refusing database stops nothing).
}  // namespace

void ingest(ArchiveWriter& w, const std::string& db, transport::MessageFeed& feed, double keep_days, IngestCounts& c,
            const IngestLog& logger) {
  g_log = &logger;
  std::map<std::string, SequenceState> seqs;
  Storage storage(w, db);
  Batch batch;
  auto last_bad_log = Clock::now() - std::chrono::hours(1);
  auto last_prune = Clock::now(), last_report = Clock::now();
  while (true) {
    const bool more = feed.take(batch);
    storage.store(batch, seqs, c, &last_bad_log, !more);
    if (keep_days > 0 && Clock::now() - last_prune > std::chrono::seconds(1)) {
      last_prune = Clock::now();
      prune_step(w, keep_days, c);
    }
    if (Clock::now() - last_report > std::chrono::seconds(10)) {
      last_report = Clock::now();
      log(1, "stored %llu frames, %llu duplicates, %llu refused, %llu gaps, %llu pruned, %llu not stored",
          ull(c.stored), ull(c.duplicate), ull(c.bad), ull(c.gaps), ull(c.pruned), ull(c.unstored));
    }
    if (!more) break;
  }
  g_log = nullptr;
}

}  // namespace fgmcal
