// Archive: calibrated SslFrames in one SQLite database (WAL mode), written by
// fgm-archive's ingest and import, read by its HAPI server.
//
// One row per frame (its metadata and bx, by, bz as blobs of little-endian
// doubles, exactly the frame's values); one row per dataset ("tha_fgh_ssl":
// probe, data type, coordinates) with the time span it holds; one row per
// sequence gap seen on the live feed. A frame is keyed by (dataset, time of
// its first sample): storing the same frame twice stores it once, which makes
// import idempotent.
//
// Thread-safety: an ArchiveWriter or ArchiveReader belongs to one thread
// (SQLite's rule for a connection opened NOMUTEX). Any number of readers, in
// any threads or processes, may read while one writer writes (WAL).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "fgmcal/status.h"

// SQLite's handles, opaque here: SQLite is the archive's inside (linked
// PRIVATE), its users neither include nor link it.
struct sqlite3;
struct sqlite3_stmt;

namespace themis::fgm::v1 {
class SslFrame;
class SpinFit;
}  // namespace themis::fgm::v1

namespace fgmcal {

// The mission's variable naming: <probe>_<fgl|fgh|fge>_<ssl|dsl|gse|gsm>; the
// spin fits are <probe>_fgs_<dsl|gse|gsm>.
std::string dataset_name(std::string_view probe, int datatype, int coordinates);

struct DatasetInfo {
  int64_t id = 0;
  std::string name, probe, datatype, coordinates;  // "tha_fgh_ssl", "tha", "fgh", "ssl"
  double start = 0;                                // time of the first sample held (unix s)
  double stop = 0;                                 // time just after the last sample held: last + 1 / rate
  double max_span = 0;                             // the longest frame held, s (bounds the time-index search)
  double rate = 0;                                 // sample rate of the newest frame, Hz
  double modified = 0;                             // wall-clock unix time of the last change
};

// One stored frame as a reader sees it. The pointers stay valid until the
// next row is read; values are unaligned little-endian doubles.
struct StoredFrame {
  double start_time = 0, sample_rate = 0;
  uint32_t samples = 0;
  uint32_t flags = 0;
  uint64_t cal_version = 0;
  uint64_t sequence = 0;
  double cal_time = 0;  // unix s of the cal record used for sample 0
  const unsigned char* bx = nullptr;
  const unsigned char* by = nullptr;
  const unsigned char* bz = nullptr;
};

// What a spin fit holds beyond its vectors (SpinFit a, sigma, npoints), kept
// per probe and fit time for the daily L2 file's thP_fgs_a/_sigma/_npoints.
struct StoredFitStats {
  double time = 0, a = 0, sigma = 0;
  uint32_t npoints = 0;
};

// Frames of one probe and UT day stored after a given row (ArchiveReader::
// changes_since): what the daily L2 files must be rewritten for. A frame
// reaching across midnight counts for both days.
struct ArchiveChange {
  std::string probe;
  int64_t day = 0;                      // UT day: floor(unix s / 86400)
  int64_t first_row = 0, last_row = 0;  // of the frames stored
};

class ArchiveWriter {
 public:
  // Opens (creating when missing) the database at `path`, WAL mode, schema in
  // place. An archive made by an earlier version may first need an index
  // built over every frame (minutes for years of data): `note`, when given,
  // is told so before it starts.
  static Result<ArchiveWriter> open(const std::string& path,
                                    const std::function<void(const std::string&)>& note = nullptr);
  ArchiveWriter(ArchiveWriter&& o) noexcept;
  ArchiveWriter& operator=(ArchiveWriter&& o) noexcept;
  ~ArchiveWriter();

  // Transactions: every insert between begin() and commit() becomes durable
  // (to the WAL) at commit(); a crash loses at most the open transaction.
  Status begin();
  Status commit();
  // Stores `f` (SSL or DSL, by its coordinates field). Sets *stored to false
  // when a frame of the same dataset and first-sample time is already there.
  // REQUIRES: f.bx/by/bz have the same length; inside begin()..commit().
  Status insert(const themis::fgm::v1::SslFrame& f, bool* stored);
  // Stores a spin fit as one sample (at its time, rate 1 / spin period) of
  // each dataset <probe>_fgs_dsl, and _gse, _gsm where the fit carries them.
  // *stored counts the datasets it was new to. REQUIRES: inside begin()..commit().
  Status insert_spin_fit(const themis::fgm::v1::SpinFit& f, int* stored);
  // Records a sequence gap on the live feed of `dataset_name`'s topic.
  Status add_gap(const std::string& dataset, uint64_t after_sequence, uint64_t next_sequence, double time);
  // Deletes at most `max_frames` frames of each dataset that ended more than
  // `keep_s` before that dataset's newest sample; returns how many went.
  // Small batches keep each call short, so ingest is never held up for long.
  Result<uint64_t> prune(double keep_s, int max_frames);

  // After a failed begin/insert/commit (a full disk, a read-only file
  // system, an I/O error): rolls the open transaction back and re-reads the
  // datasets, so the writer is as it was after the last commit and the next
  // begin() may be tried again.
  void abandon();
  // Returns true iff the file at the writer's path is no longer the one it
  // has open (removed or replaced under it: what it writes would be lost).
  bool file_replaced() const;

 private:
  ArchiveWriter() = default;
  Result<int64_t> dataset_id(const std::string& name, std::string_view probe, std::string_view datatype,
                             std::string_view coords);
  Status flush_spans();
  // Stores f in dataset <probe>_<datatype>_<coords>.
  Status store(const themis::fgm::v1::SslFrame& f, const char* datatype, const char* coords, bool* stored);

  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  std::string path_;
  uint64_t inode_ = 0, device_ = 0;  // of the file opened
  bool spans_loaded_ = false;
  Status load_spans();
  struct Span {
    int64_t id;
    double start, stop, max_span, rate;
    bool dirty;
  };
  std::vector<std::pair<std::string, Span>> spans_;  // a handful of datasets: a vector is enough
};

class ArchiveReader {
 public:
  // Opens `path` read-only (SQLITE_OPEN_READONLY): a reader cannot change the archive.
  static Result<ArchiveReader> open(const std::string& path);
  ArchiveReader(ArchiveReader&& o) noexcept;
  ArchiveReader& operator=(ArchiveReader&& o) noexcept;
  ~ArchiveReader();

  // Every dataset that holds at least one frame, by name.
  Result<std::vector<DatasetInfo>> datasets();
  // Makes every later query on this reader see one state of the archive
  // (a read transaction: the one at the next query), until the reader is
  // destroyed; frames stored meanwhile are not seen. A response counted in
  // one query and sent from another relies on it.
  Status begin_snapshot();
  // What frames() reads of each frame: its times only (start_time,
  // sample_rate and samples; the rest zero or null, read from the index
  // frames_spans alone where the archive has it), or everything.
  enum class Columns { kTimes, kValues };
  // Calls `fn` for each frame of `ds` that may hold a sample in [start, stop),
  // in order of first-sample time, until `fn` returns false. Reads row by
  // row: memory does not grow with the span.
  Status frames(const DatasetInfo& ds, double start, double stop, const std::function<bool(const StoredFrame&)>& fn,
                Columns columns = Columns::kValues);
  // Number of gaps recorded for `ds` in [start, stop).
  Result<int64_t> gaps(const DatasetInfo& ds, double start, double stop);
  // Each (probe, UT day) with frames stored in rows after `row` (rows are
  // numbered in the order they were stored), by probe and day.
  Result<std::vector<ArchiveChange>> changes_since(int64_t row);
  // Calls `fn` for the fit statistics of `probe` with time in [start, stop),
  // in time order. An archive made before they were kept has none.
  Status spin_fit_stats(const std::string& probe, double start, double stop,
                        const std::function<void(const StoredFitStats&)>& fn);

 private:
  ArchiveReader() = default;
  sqlite3* db_ = nullptr;
  std::string path_;
};

}  // namespace fgmcal
