// CalFile: the records of one mission cal file (th?_fgmcal.txt).
//
// Format (document section 4): one record a line, whitespace separated,
//   YYYY-MM-DDThh:mm:ss.sssZ  Ox Oy Oz  m00 m01 m02 m10 m11 m12 m20 m21 m22  spin_period
// plus, in the probe-E files since 2024, two more tokens bz_intercept bz_slope.
// Blank lines, CRLF line ends and '#' comment lines are tolerated. The document
// prints en-dashes for minus signs, so U+2013 is read as '-'.
//
// Thread-safety: a CalFile is immutable after parse; const methods are safe
// from any number of threads.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "fgmcal/probe.h"
#include "fgmcal/shortest_double.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct CalRecord {
  double time = 0.0;                                     // unix seconds UTC of validity start
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();      // Ocal, nT in SSL, subtracted after Mcal
  Eigen::Matrix3d matrix = Eigen::Matrix3d::Identity();  // Mcal, M(r,c) = token m[3r+c]
  double spin_period = 0.0;                              // seconds, > 0
  double bz_intercept = 0.0;                             // nT (16-token probe-E records)
  double bz_slope = 0.0;                                 // nT per hour
  bool has_bz_drift = false;                             // true iff the line had 16 tokens
};

struct CalParseOptions {
  int probe = -1;  // index into kProbeNames; -1: from the file name (th?_fgmcal...), if it says
  // The mission's rule (spedas profile): tokens 14-15 are read for probe E
  // only, a 16-token line elsewhere is a 14-token record, and a 16-token line
  // in a file of unknown probe is an error. false: read them for any probe.
  bool bz_drift_probe_e_only = false;
};

class CalFile {
 public:
  CalFile() = default;

  // Parses the text of a cal file. `name` is used in error messages, which
  // read "<name>:<line>: <what> (token <k> '<text>')". Returns an error iff a
  // line has the wrong token count, a token is not a finite number, the time
  // is unparsable, times are not strictly increasing, the matrix is singular,
  // the spin period is not > 0, the file holds no record, or (with
  // opts.bz_drift_probe_e_only) a 16-token line is in a file of unknown probe.
  static Result<CalFile> parse(std::string_view text, std::string name, CalParseOptions opts = {});

  // Reads and parses `path`.
  static Result<CalFile> load(const std::string& path, CalParseOptions opts = {});

  // REQUIRES: records non-empty and strictly increasing in time.
  static CalFile from_records(std::vector<CalRecord> records, std::string name, int probe = -1);

  // Writes the records in the same format; shortest round-trip numbers, so
  // parse(to_text()) gives identical values except times (printed to 1 ms).
  std::string to_text() const;

  // Index of the record in force at data time t: the last record with
  // time <= t; the first record for t before it. O(log n).
  // REQUIRES: !empty().
  size_t select(double t) const;

  // The data time at which the record after `index` takes over, or +inf.
  double next_change(size_t index) const;

  // Returns the Ocal z correction for a sample at t using record `index`:
  // intercept + slope*(t - t_rec)/3600, also before the first record (the
  // first record's formula, slope extrapolated backwards, as the mission
  // does); after the last record's time, that record's intercept alone.
  double bz_correction(size_t index, double t) const;

  bool empty() const { return records_.empty(); }
  size_t size() const { return records_.size(); }
  const CalRecord& operator[](size_t i) const { return records_[i]; }
  const std::vector<CalRecord>& records() const { return records_; }
  const std::string& name() const { return name_; }
  // The probe (index into kProbeNames) this file is for, or -1 if unknown.
  int probe() const { return probe_; }

 private:
  std::vector<CalRecord> records_;
  std::string name_;
  int probe_ = -1;
};

// Formats one record as a cal-file line (no line end).
std::string format_cal_record(const CalRecord& r);

}  // namespace fgmcal
