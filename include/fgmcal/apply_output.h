// Where `fgmcal apply` writes the calibrated rows: a CSV file (written under
// <path>.part and renamed on success, so a failed run leaves nothing under
// the name), stdout ("-"), or an ISTP CDF when the path ends in ".cdf"
// (l2_cdf.h; the rows reach it through the products' row sink).
// Thread-safety: one ApplyOutput per thread.
#pragma once

#include <cstdio>
#include <memory>
#include <string>

#include "fgmcal/calibrated_csv.h"
#include "fgmcal/l2_cdf.h"
#include "fgmcal/offline_products.h"
#include "fgmcal/part_file.h"
#include "fgmcal/status.h"

namespace fgmcal {

// Returns true iff `path` names a CDF output (ends in ".cdf", any case).
bool is_cdf_path(const std::string& path);

struct ApplyOutputArgs {
  std::string path;              // "-" = stdout
  std::string probe;             // for CDF names; REQUIRES: set for a CDF
  CalibratedCsvColumns columns;  // what the rows carry (CDF variables)
  std::string source;            // the input's name (CDF TEXT)
  std::string generated_by;
  // Rows into this file, which another owns (the daily L2 file of all data
  // types, l2_day.h); then `path` only names it and finish() does not close it.
  L2CdfWriter* shared_cdf = nullptr;
};

class ApplyOutput {
 public:
  static Result<std::unique_ptr<ApplyOutput>> open(const ApplyOutputArgs& a);
  ~ApplyOutput();
  // The CSV stream, or nullptr for a CDF (calibrate_csv then writes no text).
  std::FILE* csv() const { return file_; }
  bool to_stdout() const { return path_ == "-"; }
  // A CDF takes every row from `p` (OfflineProducts::set_row_sink).
  void attach(OfflineProducts& p);
  // Ends the output: on `run` ok, flushes and moves it into place; else
  // removes the partial file. Returns `run`'s error or the output's own.
  Status finish(Status run);

 private:
  ApplyOutput() = default;
  std::string path_;
  std::FILE* file_ = nullptr;    // stdout or part_'s
  PartFile part_;                // a CSV file
  std::unique_ptr<char[]> buf_;  // stdout's buffer
  std::unique_ptr<L2CdfWriter> cdf_;
  L2CdfWriter* shared_ = nullptr;
};

}  // namespace fgmcal
