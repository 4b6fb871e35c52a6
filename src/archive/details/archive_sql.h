// The archive's SQLite vocabulary, shared by its writer and reader: the
// schema, a statement finalized with its scope, errors naming the file.
// Private to the archive.
#pragma once

#include <sqlite3.h>

#include <chrono>
#include <string>

#include "details/wall_clock.h"
#include "fgmcal/status.h"

namespace fgmcal::details {

constexpr const char* kDataTypes[] = {"fgl", "fgh", "fge"};
constexpr const char* kCoordinates[] = {"ssl", "dsl", "gse", "gsm"};  // proto Coordinates order

// The schema. `frames_by_time` is the (probe, data type, coordinates, time)
// index: the dataset id stands for the first three. `frames_spans` covers
// what a range's sample count needs (a binary response's length), so the
// count reads no frame row: a row holds its blobs, nearly a 64 KiB page each
// (counting a day of FGH read 354 MB in 23 ms, the index 1.5 ms). An archive
// made before it gets it at its writer's next open, reading every row once.
inline constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS datasets(
  id INTEGER PRIMARY KEY, name TEXT UNIQUE NOT NULL,
  probe TEXT NOT NULL, datatype TEXT NOT NULL, coordinates TEXT NOT NULL,
  start REAL NOT NULL, stop REAL NOT NULL, max_span REAL NOT NULL, rate REAL NOT NULL, modified REAL NOT NULL);
CREATE TABLE IF NOT EXISTS frames(
  dataset INTEGER NOT NULL REFERENCES datasets(id),
  t0 REAL NOT NULL, t_end REAL NOT NULL, rate REAL NOT NULL, n INTEGER NOT NULL,
  sequence INTEGER NOT NULL, cal_version INTEGER NOT NULL, cal_time REAL NOT NULL, cal_file TEXT NOT NULL,
  flags INTEGER NOT NULL, records_used INTEGER NOT NULL, filter_model TEXT NOT NULL, profile TEXT NOT NULL,
  spin_period REAL NOT NULL, range INTEGER NOT NULL, mode INTEGER NOT NULL, filter INTEGER NOT NULL,
  bx BLOB NOT NULL, by BLOB NOT NULL, bz BLOB NOT NULL);
CREATE UNIQUE INDEX IF NOT EXISTS frames_by_time ON frames(dataset, t0);
CREATE INDEX IF NOT EXISTS frames_spans ON frames(dataset, t0, t_end, rate, n);
CREATE TABLE IF NOT EXISTS gaps(
  dataset INTEGER NOT NULL, after_sequence INTEGER NOT NULL, next_sequence INTEGER NOT NULL, t REAL NOT NULL);
CREATE INDEX IF NOT EXISTS gaps_by_time ON gaps(dataset, t);
CREATE TABLE IF NOT EXISTS fit_stats(
  probe TEXT NOT NULL, t REAL NOT NULL, a REAL NOT NULL, sigma REAL NOT NULL, npoints INTEGER NOT NULL,
  PRIMARY KEY(probe, t)) WITHOUT ROWID;
)sql";

inline Status sql_error(sqlite3* db, const std::string& path, const char* what) {
  return Status::io_error(path + ": " + what + ": " + (db ? sqlite3_errmsg(db) : "out of memory"));
}

inline Status exec(sqlite3* db, const std::string& path, const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string why = err ? err : sqlite3_errmsg(db);
    sqlite3_free(err);
    return Status::io_error(path + ": " + why);
  }
  return Status::ok();
}

// A prepared statement finalized when it goes out of scope.
struct Stmt {
  sqlite3_stmt* s = nullptr;
  ~Stmt() { sqlite3_finalize(s); }
};

}  // namespace fgmcal::details
