#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <utility>

#include "details/archive_sql.h"
#include "fgm.pb.h"
#include "fgmcal/archive.h"

namespace fgmcal {

using namespace details;  // NOLINT: the archive's own SQL vocabulary

std::string dataset_name(std::string_view probe, int datatype, int coordinates) {
  std::string n(probe);
  n += '_';
  n += kDataTypes[std::clamp(datatype, 0, 2)];
  n += '_';
  n += kCoordinates[std::clamp(coordinates, 0, 3)];
  return n;
}

// ---- writer ----

namespace {

// True when `db` holds frames but not yet the index `frames_spans` (an
// archive made before it): kSchema's CREATE INDEX will read every row.
bool spans_index_missing(sqlite3* db) {
  Stmt q;
  if (sqlite3_prepare_v2(db,
                         "SELECT EXISTS(SELECT 1 FROM sqlite_master WHERE name='frames') AND "
                         "NOT EXISTS(SELECT 1 FROM sqlite_master WHERE name='frames_spans')",
                         -1, &q.s, nullptr) != SQLITE_OK) {
    return false;
  }
  return sqlite3_step(q.s) == SQLITE_ROW && sqlite3_column_int(q.s, 0) != 0;
}

}  // namespace

Result<ArchiveWriter> ArchiveWriter::open(const std::string& path,
                                          const std::function<void(const std::string&)>& note) {
  ArchiveWriter w;
  w.path_ = path;
  if (sqlite3_open_v2(path.c_str(), &w.db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                      nullptr) != SQLITE_OK) {
    return sql_error(w.db_, path, "cannot open");
  }
  sqlite3_busy_timeout(w.db_, 5000);
  // WAL: readers never block the writer nor see a half-written transaction;
  // synchronous=NORMAL syncs at checkpoints, so a power cut may lose the
  // last transactions but never corrupts the file (SQLite's WAL guarantee).
  // 64 KiB pages (set before the first table; ignored for an existing file):
  // a frame's blobs are tens of KiB, and with 4 KiB pages the writes go out
  // page by page, a syscall each, which is most of ingest's cost.
  for (const char* sql :
       {"PRAGMA page_size=65536", "PRAGMA journal_mode=WAL", "PRAGMA synchronous=NORMAL", "PRAGMA cache_size=-65536"}) {
    if (Status st = exec(w.db_, path, sql); !st.is_ok()) return st;
  }
  if (note && spans_index_missing(w.db_)) {
    note(path +
         ": building the index frames_spans over every stored frame (once, for an archive made "
         "before it: it reads the whole file)");
  }
  if (Status st = exec(w.db_, path, kSchema); !st.is_ok()) return st;
  const char* ins =
      "INSERT OR IGNORE INTO frames(dataset,t0,t_end,rate,n,sequence,cal_version,cal_time,cal_file,flags,"
      "records_used,filter_model,profile,spin_period,range,mode,filter,bx,by,bz) "
      "VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)";
  if (sqlite3_prepare_v2(w.db_, ins, -1, &w.insert_, nullptr) != SQLITE_OK) {
    return sql_error(w.db_, path, "cannot prepare the frame insert");
  }
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    w.inode_ = st.st_ino;
    w.device_ = st.st_dev;
  }
  if (Status st2 = w.load_spans(); !st2.is_ok()) return st2;
  return w;
}

Status ArchiveWriter::load_spans() {
  spans_.clear();
  spans_loaded_ = false;
  Stmt q;
  if (sqlite3_prepare_v2(db_, "SELECT id,name,start,stop,max_span,rate FROM datasets", -1, &q.s, nullptr) !=
      SQLITE_OK) {
    return sql_error(db_, path_, "cannot read the datasets");
  }
  while (sqlite3_step(q.s) == SQLITE_ROW) {
    spans_.push_back({reinterpret_cast<const char*>(sqlite3_column_text(q.s, 1)),
                      Span{sqlite3_column_int64(q.s, 0), sqlite3_column_double(q.s, 2), sqlite3_column_double(q.s, 3),
                           sqlite3_column_double(q.s, 4), sqlite3_column_double(q.s, 5), false}});
  }
  spans_loaded_ = true;
  return Status::ok();
}

void ArchiveWriter::abandon() {
  if (!sqlite3_get_autocommit(db_)) (void)exec(db_, path_, "ROLLBACK");
  // The cache may hold datasets the rolled-back transaction created: read
  // it again (a failure leaves it empty, and the next try reads it anew).
  (void)load_spans();
}

bool ArchiveWriter::file_replaced() const {
  struct stat st {};
  if (::stat(path_.c_str(), &st) != 0) return errno == ENOENT;
  return st.st_ino != inode_ || st.st_dev != device_;
}

ArchiveWriter::ArchiveWriter(ArchiveWriter&& o) noexcept {
  *this = std::move(o);
}

ArchiveWriter& ArchiveWriter::operator=(ArchiveWriter&& o) noexcept {
  if (this != &o) {
    std::swap(db_, o.db_);
    std::swap(insert_, o.insert_);
    std::swap(path_, o.path_);
    std::swap(spans_, o.spans_);
    std::swap(inode_, o.inode_);
    std::swap(spans_loaded_, o.spans_loaded_);
    std::swap(device_, o.device_);
  }
  return *this;
}

ArchiveWriter::~ArchiveWriter() {
  sqlite3_finalize(insert_);
  sqlite3_close(db_);
}

Status ArchiveWriter::begin() {
  return exec(db_, path_, "BEGIN IMMEDIATE");
}

Status ArchiveWriter::commit() {
  if (Status st = flush_spans(); !st.is_ok()) {
    (void)exec(db_, path_, "ROLLBACK");
    return st;
  }
  return exec(db_, path_, "COMMIT");
}

Result<int64_t> ArchiveWriter::dataset_id(const std::string& name, std::string_view probe, std::string_view datatype,
                                          std::string_view coords) {
  if (!spans_loaded_)
    if (Status st = load_spans(); !st.is_ok()) return st;
  for (auto& [n, s] : spans_)
    if (n == name) return s.id;
  Stmt q;
  if (sqlite3_prepare_v2(db_,
                         "INSERT INTO datasets(name,probe,datatype,coordinates,start,stop,max_span,rate,modified) "
                         "VALUES(?,?,?,?,0,0,0,0,0)",
                         -1, &q.s, nullptr) != SQLITE_OK) {
    return sql_error(db_, path_, "cannot add a dataset");
  }
  sqlite3_bind_text(q.s, 1, name.data(), static_cast<int>(name.size()), SQLITE_TRANSIENT);
  sqlite3_bind_text(q.s, 2, probe.data(), static_cast<int>(probe.size()), SQLITE_TRANSIENT);
  sqlite3_bind_text(q.s, 3, datatype.data(), static_cast<int>(datatype.size()), SQLITE_TRANSIENT);
  sqlite3_bind_text(q.s, 4, coords.data(), static_cast<int>(coords.size()), SQLITE_TRANSIENT);
  if (sqlite3_step(q.s) != SQLITE_DONE) return sql_error(db_, path_, "cannot add a dataset");
  const int64_t id = sqlite3_last_insert_rowid(db_);
  // A dataset with no frame yet is not listed (datasets() reads only those
  // with frames), so an empty span here is harmless.
  spans_.push_back({name, Span{id, 0, 0, 0, 0, false}});
  return id;
}

Status ArchiveWriter::insert(const themis::fgm::v1::SslFrame& f, bool* stored) {
  *stored = false;
  const int n = f.bx_size();
  if (n == 0 || f.by_size() != n || f.bz_size() != n || !(f.sample_rate() > 0) || !std::isfinite(f.start_time())) {
    return Status::invalid_argument("frame " + std::to_string(f.sequence()) + " of " + f.probe() +
                                    ": no samples, unequal vector lengths or no usable time/rate");
  }
  const int dt = static_cast<int>(f.datatype()), co = static_cast<int>(f.coordinates());
  if (dt < 0 || dt > 2 || co < 0 || co > 3) return Status::invalid_argument("frame of " + f.probe() + ": bad type");
  return store(f, kDataTypes[dt], kCoordinates[co], stored);
}

Status ArchiveWriter::insert_spin_fit(const themis::fgm::v1::SpinFit& fit, int* stored) {
  *stored = 0;
  if (!(fit.spin_period() > 0) || !std::isfinite(fit.time()))
    return Status::invalid_argument("spin fit of " + fit.probe() + ": no usable time or spin period");
  // One sample at the spin's time, sampled once a spin.
  themis::fgm::v1::SslFrame f;
  f.set_probe(fit.probe());
  f.set_start_time(fit.time());
  f.set_sample_rate(1.0 / fit.spin_period());
  f.set_cal_version(fit.cal_version());
  f.set_profile(fit.profile());
  f.set_spin_period(fit.spin_period());
  const double dsl[3] = {fit.bx(), fit.by(), fit.bz()};
  for (const auto& [coords, v] :
       {std::pair{"dsl", dsl}, std::pair{"gse", fit.gse_size() == 3 ? fit.gse().data() : nullptr},
        std::pair{"gsm", fit.gsm_size() == 3 ? fit.gsm().data() : nullptr}}) {
    if (!v) continue;
    f.clear_bx();
    f.clear_by();
    f.clear_bz();
    f.add_bx(v[0]);
    f.add_by(v[1]);
    f.add_bz(v[2]);
    bool one = false;
    if (Status st = store(f, "fgs", coords, &one); !st.is_ok()) return st;
    *stored += one ? 1 : 0;
  }
  // What the vectors' rows cannot hold: the daily L2 file's thP_fgs_a, _sigma, _npoints.
  Stmt q;
  if (sqlite3_prepare_v2(db_, "INSERT OR IGNORE INTO fit_stats(probe,t,a,sigma,npoints) VALUES(?,?,?,?,?)", -1, &q.s,
                         nullptr) != SQLITE_OK) {
    return sql_error(db_, path_, "cannot prepare the fit statistics insert");
  }
  sqlite3_bind_text(q.s, 1, fit.probe().data(), static_cast<int>(fit.probe().size()), SQLITE_STATIC);
  sqlite3_bind_double(q.s, 2, fit.time());
  sqlite3_bind_double(q.s, 3, fit.a());
  sqlite3_bind_double(q.s, 4, fit.sigma());
  sqlite3_bind_int64(q.s, 5, fit.npoints());
  if (sqlite3_step(q.s) != SQLITE_DONE) return sql_error(db_, path_, "cannot store the fit statistics");
  return Status::ok();
}

Status ArchiveWriter::store(const themis::fgm::v1::SslFrame& f, const char* datatype, const char* coords,
                            bool* stored) {
  const int n = f.bx_size();
  const std::string name = f.probe() + "_" + datatype + "_" + coords;
  auto id = dataset_id(name, f.probe(), datatype, coords);
  if (!id.is_ok()) return id.status();
  const double t0 = f.start_time(), t_end = t0 + n / f.sample_rate();
  sqlite3_stmt* s = insert_;
  sqlite3_reset(s);
  sqlite3_bind_int64(s, 1, id.value());
  sqlite3_bind_double(s, 2, t0);
  sqlite3_bind_double(s, 3, t_end);
  sqlite3_bind_double(s, 4, f.sample_rate());
  sqlite3_bind_int(s, 5, n);
  sqlite3_bind_int64(s, 6, static_cast<int64_t>(f.sequence()));
  sqlite3_bind_int64(s, 7, static_cast<int64_t>(f.cal_version()));
  sqlite3_bind_double(s, 8, f.cal_time());
  sqlite3_bind_text(s, 9, f.cal_file().data(), static_cast<int>(f.cal_file().size()), SQLITE_STATIC);
  sqlite3_bind_int64(s, 10, f.flags());
  sqlite3_bind_int64(s, 11, f.records_used());
  sqlite3_bind_text(s, 12, f.filter_model().data(), static_cast<int>(f.filter_model().size()), SQLITE_STATIC);
  sqlite3_bind_text(s, 13, f.profile().data(), static_cast<int>(f.profile().size()), SQLITE_STATIC);
  sqlite3_bind_double(s, 14, f.spin_period());
  sqlite3_bind_int64(s, 15, f.range());
  sqlite3_bind_int64(s, 16, f.mode());
  sqlite3_bind_int64(s, 17, f.filter());
  // The repeated double fields are contiguous little-endian doubles on this
  // (x86-64) target: the blob is their bytes, so a reader gets the exact values.
  const int bytes = n * static_cast<int>(sizeof(double));
  sqlite3_bind_blob(s, 18, f.bx().data(), bytes, SQLITE_STATIC);
  sqlite3_bind_blob(s, 19, f.by().data(), bytes, SQLITE_STATIC);
  sqlite3_bind_blob(s, 20, f.bz().data(), bytes, SQLITE_STATIC);
  const int rc = sqlite3_step(s);
  sqlite3_reset(s);
  sqlite3_clear_bindings(s);
  if (rc != SQLITE_DONE) return sql_error(db_, path_, "cannot store a frame");
  if (sqlite3_changes(db_) == 0) return Status::ok();  // already there
  *stored = true;
  for (auto& [nm, sp] : spans_) {
    if (nm != name) continue;
    const bool first = sp.stop == 0 && sp.start == 0;
    sp.start = first ? t0 : std::min(sp.start, t0);
    if (first || t_end >= sp.stop) sp.rate = f.sample_rate();
    sp.stop = first ? t_end : std::max(sp.stop, t_end);
    sp.max_span = std::max(sp.max_span, t_end - t0);
    sp.dirty = true;
  }
  return Status::ok();
}

Status ArchiveWriter::flush_spans() {
  Stmt q;
  if (sqlite3_prepare_v2(db_, "UPDATE datasets SET start=?,stop=?,max_span=?,rate=?,modified=? WHERE id=?", -1, &q.s,
                         nullptr) != SQLITE_OK) {
    return sql_error(db_, path_, "cannot update a dataset");
  }
  const double now = wall_now();
  for (auto& [nm, sp] : spans_) {
    if (!sp.dirty) continue;
    sqlite3_reset(q.s);
    sqlite3_bind_double(q.s, 1, sp.start);
    sqlite3_bind_double(q.s, 2, sp.stop);
    sqlite3_bind_double(q.s, 3, sp.max_span);
    sqlite3_bind_double(q.s, 4, sp.rate);
    sqlite3_bind_double(q.s, 5, now);
    sqlite3_bind_int64(q.s, 6, sp.id);
    if (sqlite3_step(q.s) != SQLITE_DONE) return sql_error(db_, path_, "cannot update a dataset");
    sp.dirty = false;
  }
  return Status::ok();
}

Status ArchiveWriter::add_gap(const std::string& dataset, uint64_t after_sequence, uint64_t next_sequence,
                              double time) {
  for (auto& [nm, sp] : spans_) {
    if (nm != dataset) continue;
    Stmt q;
    if (sqlite3_prepare_v2(db_, "INSERT INTO gaps(dataset,after_sequence,next_sequence,t) VALUES(?,?,?,?)", -1, &q.s,
                           nullptr) != SQLITE_OK) {
      return sql_error(db_, path_, "cannot record a gap");
    }
    sqlite3_bind_int64(q.s, 1, sp.id);
    sqlite3_bind_int64(q.s, 2, static_cast<int64_t>(after_sequence));
    sqlite3_bind_int64(q.s, 3, static_cast<int64_t>(next_sequence));
    sqlite3_bind_double(q.s, 4, time);
    if (sqlite3_step(q.s) != SQLITE_DONE) return sql_error(db_, path_, "cannot record a gap");
    return Status::ok();
  }
  return Status::ok();  // a gap before any frame of the dataset: nothing to attach it to
}

Result<uint64_t> ArchiveWriter::prune(double keep_s, int max_frames) {
  uint64_t gone = 0;
  Stmt del, first;
  if (sqlite3_prepare_v2(db_,
                         "DELETE FROM frames WHERE rowid IN (SELECT rowid FROM frames WHERE dataset=? AND t0<? "
                         "ORDER BY t0 LIMIT ?) AND t_end<?",
                         -1, &del.s, nullptr) != SQLITE_OK ||
      sqlite3_prepare_v2(db_, "SELECT min(t0) FROM frames WHERE dataset=?", -1, &first.s, nullptr) != SQLITE_OK) {
    return sql_error(db_, path_, "cannot prepare the retention delete");
  }
  for (auto& [nm, sp] : spans_) {
    if (sp.stop == 0) continue;
    const double cut = sp.stop - keep_s;
    if (sp.start >= cut) continue;
    sqlite3_reset(del.s);
    sqlite3_bind_int64(del.s, 1, sp.id);
    sqlite3_bind_double(del.s, 2, cut);
    sqlite3_bind_int(del.s, 3, max_frames);
    sqlite3_bind_double(del.s, 4, cut);
    if (sqlite3_step(del.s) != SQLITE_DONE) return sql_error(db_, path_, "cannot delete old frames");
    gone += static_cast<uint64_t>(sqlite3_changes(db_));
    sqlite3_reset(first.s);
    sqlite3_bind_int64(first.s, 1, sp.id);
    if (sqlite3_step(first.s) == SQLITE_ROW && sqlite3_column_type(first.s, 0) != SQLITE_NULL) {
      sp.start = sqlite3_column_double(first.s, 0);
      sp.dirty = true;
    }
    Stmt g;
    if (sqlite3_prepare_v2(db_, "DELETE FROM gaps WHERE dataset=? AND t<?", -1, &g.s, nullptr) == SQLITE_OK) {
      sqlite3_bind_int64(g.s, 1, sp.id);
      sqlite3_bind_double(g.s, 2, sp.start);
      (void)sqlite3_step(g.s);
    }
  }
  return gone;
}

}  // namespace fgmcal
