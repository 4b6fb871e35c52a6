#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "details/archive_sql.h"
#include "fgm.pb.h"
#include "fgmcal/archive.h"

namespace fgmcal {

using namespace details;  // NOLINT: the archive's own SQL vocabulary

// ---- reader ----

Result<ArchiveReader> ArchiveReader::open(const std::string& path) {
  ArchiveReader r;
  r.path_ = path;
  if (sqlite3_open_v2(path.c_str(), &r.db_, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, nullptr) != SQLITE_OK) {
    return sql_error(r.db_, path, "cannot open read-only");
  }
  sqlite3_busy_timeout(r.db_, 5000);
  return r;
}

ArchiveReader::ArchiveReader(ArchiveReader&& o) noexcept {
  *this = std::move(o);
}

ArchiveReader& ArchiveReader::operator=(ArchiveReader&& o) noexcept {
  if (this != &o) {
    std::swap(db_, o.db_);
    std::swap(path_, o.path_);
  }
  return *this;
}

ArchiveReader::~ArchiveReader() {
  sqlite3_close(db_);
}

Result<std::vector<DatasetInfo>> ArchiveReader::datasets() {
  Stmt q;
  // Only datasets with frames: one whose frames were all pruned, or whose
  // first transaction was lost, is not offered.
  if (sqlite3_prepare_v2(db_,
                         "SELECT id,name,probe,datatype,coordinates,start,stop,max_span,rate,modified FROM datasets d "
                         "WHERE stop > 0 AND EXISTS (SELECT 1 FROM frames f WHERE f.dataset=d.id) ORDER BY name",
                         -1, &q.s, nullptr) != SQLITE_OK) {
    return sql_error(db_, path_, "cannot read the datasets");
  }
  std::vector<DatasetInfo> out;
  int rc;
  while ((rc = sqlite3_step(q.s)) == SQLITE_ROW) {
    DatasetInfo d;
    d.id = sqlite3_column_int64(q.s, 0);
    auto text = [&](int c) { return std::string(reinterpret_cast<const char*>(sqlite3_column_text(q.s, c))); };
    d.name = text(1);
    d.probe = text(2);
    d.datatype = text(3);
    d.coordinates = text(4);
    d.start = sqlite3_column_double(q.s, 5);
    d.stop = sqlite3_column_double(q.s, 6);
    d.max_span = sqlite3_column_double(q.s, 7);
    d.rate = sqlite3_column_double(q.s, 8);
    d.modified = sqlite3_column_double(q.s, 9);
    out.push_back(std::move(d));
  }
  if (rc != SQLITE_DONE) return sql_error(db_, path_, "cannot read the datasets");
  return out;
}

Status ArchiveReader::begin_snapshot() {
  return exec(db_, path_, "BEGIN");
}

Status ArchiveReader::frames(const DatasetInfo& ds, double start, double stop,
                             const std::function<bool(const StoredFrame&)>& fn, Columns columns) {
  Stmt q;
  const bool values = columns == Columns::kValues;
  // The index is on first-sample time: a frame that began up to max_span
  // before `start` may still reach into the range.
  if (sqlite3_prepare_v2(db_,
                         values ? "SELECT t0,rate,n,flags,cal_version,sequence,bx,by,bz,cal_time FROM frames "
                                  "WHERE dataset=? AND t0>=? AND t0<? AND t_end>? ORDER BY t0"
                                : "SELECT t0,rate,n FROM frames "
                                  "WHERE dataset=? AND t0>=? AND t0<? AND t_end>? ORDER BY t0",
                         -1, &q.s, nullptr) != SQLITE_OK) {
    return sql_error(db_, path_, "cannot query frames");
  }
  sqlite3_bind_int64(q.s, 1, ds.id);
  sqlite3_bind_double(q.s, 2, start - ds.max_span - 1.0);
  sqlite3_bind_double(q.s, 3, stop);
  sqlite3_bind_double(q.s, 4, start - 1e-3);
  int rc;
  while ((rc = sqlite3_step(q.s)) == SQLITE_ROW) {
    StoredFrame f;
    f.start_time = sqlite3_column_double(q.s, 0);
    f.sample_rate = sqlite3_column_double(q.s, 1);
    f.samples = static_cast<uint32_t>(sqlite3_column_int(q.s, 2));
    if (values) {
      f.flags = static_cast<uint32_t>(sqlite3_column_int64(q.s, 3));
      f.cal_version = static_cast<uint64_t>(sqlite3_column_int64(q.s, 4));
      f.sequence = static_cast<uint64_t>(sqlite3_column_int64(q.s, 5));
      f.cal_time = sqlite3_column_double(q.s, 9);
      f.bx = static_cast<const unsigned char*>(sqlite3_column_blob(q.s, 6));
      f.by = static_cast<const unsigned char*>(sqlite3_column_blob(q.s, 7));
      f.bz = static_cast<const unsigned char*>(sqlite3_column_blob(q.s, 8));
      const size_t need = size_t{f.samples} * sizeof(double);
      if (static_cast<size_t>(sqlite3_column_bytes(q.s, 6)) < need ||
          static_cast<size_t>(sqlite3_column_bytes(q.s, 7)) < need ||
          static_cast<size_t>(sqlite3_column_bytes(q.s, 8)) < need) {
        return Status::io_error(path_ + ": frame at t0=" + std::to_string(f.start_time) + " of " + ds.name +
                                ": blobs shorter than its sample count");
      }
    }
    if (!fn(f)) return Status::ok();
  }
  if (rc != SQLITE_DONE) return sql_error(db_, path_, "cannot read frames");
  return Status::ok();
}

Result<int64_t> ArchiveReader::gaps(const DatasetInfo& ds, double start, double stop) {
  Stmt q;
  if (sqlite3_prepare_v2(db_, "SELECT count(*) FROM gaps WHERE dataset=? AND t>=? AND t<?", -1, &q.s, nullptr) !=
      SQLITE_OK) {
    return sql_error(db_, path_, "cannot count gaps");
  }
  sqlite3_bind_int64(q.s, 1, ds.id);
  sqlite3_bind_double(q.s, 2, start);
  sqlite3_bind_double(q.s, 3, stop);
  if (sqlite3_step(q.s) != SQLITE_ROW) return sql_error(db_, path_, "cannot count gaps");
  return sqlite3_column_int64(q.s, 0);
}

Result<std::vector<ArchiveChange>> ArchiveReader::changes_since(int64_t row) {
  Stmt q;
  // A frame counts for the day of its first sample and that of its last:
  // t_end is just after the last sample, so a frame ending at midnight
  // exactly does not reach the next day. CAST truncates, which is floor for
  // every time after 1970 (no FGM frame is older). Rows are the frames' rowids, which
  // grow with each insert (prune removes the oldest, never the newest).
  if (sqlite3_prepare_v2(db_,
                         "SELECT probe, day, min(r), max(r) FROM ("
                         " SELECT d.probe AS probe, CAST(f.t0 / 86400.0 AS INTEGER) AS day, f.rowid AS r"
                         " FROM frames f JOIN datasets d ON d.id = f.dataset WHERE f.rowid > ?1"
                         " UNION ALL"
                         " SELECT d.probe, CAST((f.t_end - 1e-6) / 86400.0 AS INTEGER), f.rowid"
                         " FROM frames f JOIN datasets d ON d.id = f.dataset WHERE f.rowid > ?1)"
                         " GROUP BY probe, day ORDER BY probe, day",
                         -1, &q.s, nullptr) != SQLITE_OK) {
    return sql_error(db_, path_, "cannot query what changed");
  }
  sqlite3_bind_int64(q.s, 1, row);
  std::vector<ArchiveChange> out;
  int rc;
  while ((rc = sqlite3_step(q.s)) == SQLITE_ROW) {
    out.push_back({reinterpret_cast<const char*>(sqlite3_column_text(q.s, 0)), sqlite3_column_int64(q.s, 1),
                   sqlite3_column_int64(q.s, 2), sqlite3_column_int64(q.s, 3)});
  }
  if (rc != SQLITE_DONE) return sql_error(db_, path_, "cannot query what changed");
  return out;
}

Status ArchiveReader::spin_fit_stats(const std::string& probe, double start, double stop,
                                     const std::function<void(const StoredFitStats&)>& fn) {
  Stmt q;
  if (sqlite3_prepare_v2(db_, "SELECT t,a,sigma,npoints FROM fit_stats WHERE probe=? AND t>=? AND t<? ORDER BY t", -1,
                         &q.s, nullptr) != SQLITE_OK) {
    // An archive opened read-only before any writer of this version made the table.
    if (std::strstr(sqlite3_errmsg(db_), "no such table")) return Status::ok();
    return sql_error(db_, path_, "cannot query the fit statistics");
  }
  sqlite3_bind_text(q.s, 1, probe.data(), static_cast<int>(probe.size()), SQLITE_STATIC);
  sqlite3_bind_double(q.s, 2, start);
  sqlite3_bind_double(q.s, 3, stop);
  int rc;
  while ((rc = sqlite3_step(q.s)) == SQLITE_ROW) {
    fn({sqlite3_column_double(q.s, 0), sqlite3_column_double(q.s, 1), sqlite3_column_double(q.s, 2),
        static_cast<uint32_t>(sqlite3_column_int64(q.s, 3))});
  }
  if (rc != SQLITE_DONE) return sql_error(db_, path_, "cannot read the fit statistics");
  return Status::ok();
}

}  // namespace fgmcal
