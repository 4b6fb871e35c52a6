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
                         values ? "SELECT t0,rate,n,flags,cal_version,sequence,bx,by,bz FROM frames "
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

}  // namespace fgmcal
