// The CSV input of `fgmcal apply` as calibrate_csv reads it: stdin spooled
// to a file when the DAC correction must read it twice, the DAC plan from
// the first pass, and (with the exact spin-tone removal) the rows kept from
// that pass so the second reads them back instead of parsing again.
// Thread-safety: one CsvInput per thread.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "fgmcal/cal_file.h"
#include "fgmcal/csv_apply.h"
#include "fgmcal/csv_samples.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/status.h"

namespace fgmcal {

// Removes a spooled copy of stdin when the run ends.
struct TempFile {
  std::string path;
  ~TempFile();
};

struct CsvInput {
  TempFile spooled;
  std::unique_ptr<DacPlan> plan;
  std::vector<CsvSample> kept;  // the reader may replay these: CsvInput is not moved
  std::unique_ptr<CsvSampleReader> reader;
};

struct CsvInputArgs {
  std::string in;     // path, "-" = stdin
  std::string cal;    // the cal file's path (for messages)
  std::string out;    // the output's path (for messages)
  double rate = 0.0;  // --rate
};

// Opens `a.in` and, when opts.dac_correction, runs the DAC plan's first pass.
// Returns the first input error.
Status open_csv_input(const CsvInputArgs& a, const CalOptions& opts, const CalFile& cal, const DacTable& dac_table,
                      CsvInput* in);

// The same for rows already in memory (an L1 file's series, l1_fgm.h):
// replay readers over `rows`, and the DAC plan's first pass over them.
// REQUIRES: rows outlives `in`.
Status open_rows_input(const std::vector<CsvSample>* rows, const std::string& name, const std::string& out,
                       const CalOptions& opts, const CalFile& cal, const DacTable& dac_table, CsvInput* in);

}  // namespace fgmcal
