// CsvSampleReader: streams raw FGM samples from CSV, as `fgmcal apply` reads them.
//
// Header row required; columns by name, any order, unknown columns ignored:
//   time,b1,b2,b3            required: unix seconds UTC (or ISO time), raw counts
//   datatype                 fgl|fgh|fge (default fgl)
//   rate_hz                  Hz > 0 (empty: the reader's default rate, else by type)
//   range, mode, filter      header fields (defaults 8, 0, 0)
//   spin_period              seconds (empty or 0: from the cal record)
//   probe                    tha..the; must be the cal file's probe
//   sun_pulse_time           unix s of the last sun pulse at or before the row
//                            (empty or nan: no phase reference); with the spin
//                            period it gives the spin phase, as the daemon's DSL
// Header names are case-insensitive. Counts may be written as integral
// floats (numpy's savetxt: -9.44e+03); a non-integral count is an error. A
// time far beyond any unix-seconds date (> 1e11 s, year 5138) is refused with
// the unit it looks like (ms, us, ns or CDF TT2000 ns).
// CRLF line ends and blank lines are tolerated. Errors read
// "<name>:<line>: column '<col>': <what> '<text>'".
// Thread-safety: one reader per thread.
#pragma once

#include <cstdint>
#include <istream>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "fgmcal/cal_math.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct CsvSample {
  double time = 0.0;
  int32_t b[3] = {0, 0, 0};
  SampleParams params;
  // A count was empty or NaN: the row is output as NaN with kFlagMissingCount
  // and takes no part in the DAC series (b is 0 where missing).
  bool missing = false;
  // The phase reference (NaN: none).
  double sun_pulse_time = std::numeric_limits<double>::quiet_NaN();
};

struct CsvDefaults {
  double rate_hz = 0.0;  // 0: FGL needs a rate_hz column value
  int probe = -1;        // the cal file's probe (kProbeNames index); a `probe` column must agree
};

class CsvColumns {
 public:
  static constexpr size_t kMaxColumns = 256;
  // Parses the header row; error iff a required column is missing or a name repeats.
  static Result<CsvColumns> parse(std::string_view header, const std::string& name);
  // The acquisition state of the last row parsed with it: a row whose state
  // fields read the same text takes that state without parsing it again
  // (rows of one acquisition repeat it). The views point into the rows, so a
  // cache lives no longer than the text they were parsed from.
  struct StateCache {
    bool valid = false;
    std::string_view text[7];
    SampleParams params;
  };
  // Parses one data row (no line end) into *out. `line_no` is used in messages.
  Status parse_row(std::string_view row, const CsvDefaults& d, const std::string& name, size_t line_no, CsvSample* out,
                   StateCache* cache = nullptr) const;
  size_t count() const { return ncols_; }

 private:
  enum Col { kTime, kB1, kB2, kB3, kType, kRate, kRange, kMode, kFilter, kSpin, kProbe, kSun, kNumCols };
  static const char* const kNames[kNumCols];
  struct Row;
  Status parse_time(const Row& r, CsvSample* s) const;
  Status parse_counts(const Row& r, CsvSample* s) const;
  Status parse_state(const Row& r, const CsvDefaults& d, SampleParams* p) const;
  Status parse_rate(const Row& r, const CsvDefaults& d, SampleParams* p) const;
  int index_[kNumCols] = {-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1};
  size_t ncols_ = 0;
};

class CsvSampleReader {
 public:
  // Opens `path` ("-" = stdin) and reads its header.
  static Result<std::unique_ptr<CsvSampleReader>> open(const std::string& path, CsvDefaults d);
  static Result<std::unique_ptr<CsvSampleReader>> from_stream(std::unique_ptr<std::istream> in, std::string name,
                                                              CsvDefaults d);

  // A reader that gives `rows` back (an L1 file's series); `rows` must outlive it.
  static std::unique_ptr<CsvSampleReader> replay(const std::vector<CsvSample>* rows, std::string name);

  // Appends up to `max` samples to `out`. Returns the number appended (0 at
  // end of input; fewer than `max` is not the end) or the first row error
  // (then nothing is appended). Large reads are parsed in two halves at
  // once (ThreadPool::shared()).
  Result<size_t> read(std::vector<CsvSample>& out, size_t max);

  // The next sample of `type` with all its counts (not missing) after the
  // rows read so far, read from a second reader without consuming anything
  // (false: none before the end). For the offline DAC correction's rare look
  // ahead (DacStream::settle). Works on files opened by path and on replay
  // readers; a stream gives an error.
  Result<bool> find_ahead(DataType type, CsvSample* next) const;

  size_t line() const { return line_no_; }
  uint64_t bytes_read() const { return bytes_; }

 private:
  CsvSampleReader() = default;
  // The input is read in blocks; lines are views into the block.
  static constexpr size_t kBlockBytes = size_t{4} << 20;
  static constexpr size_t kMaxLineBytes = size_t{64} << 20;
  // From this many rows a read is parsed in two halves.
  static constexpr size_t kSplitRows = 2048;
  struct Line {
    std::string_view text;
    size_t line_no;
  };
  Result<size_t> read_text(std::vector<CsvSample>& out, size_t max);
  // Up to `max` non-blank lines of the block into lines_ (fewer where the block ends).
  Status next_lines(size_t max);
  Status refill();
  std::unique_ptr<std::istream> in_;
  const std::vector<CsvSample>* replay_ = nullptr;
  size_t replay_at_ = 0;
  std::string name_;
  std::string path_;  // opened by path: find_ahead can reopen it
  CsvDefaults defaults_;
  CsvColumns cols_;
  size_t line_no_ = 0;
  uint64_t bytes_ = 0;
  std::string buf_;  // the header line
  std::vector<char> block_;
  size_t block_at_ = 0, block_end_ = 0;  // the bytes of block_ not yet taken as lines
  bool eof_ = false;
  std::vector<Line> lines_;
};

}  // namespace fgmcal
