// The CSV input of `fgmcal apply` as calibrate_csv reads it: the reader, the
// DAC correction's state when it is on, and stdin spooled to a file then (the
// correction may read ahead: DacStream::settle).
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
  std::unique_ptr<DacStream> dac;  // with the DAC correction
  std::unique_ptr<CsvSampleReader> reader;
};

struct CsvInputArgs {
  std::string in;     // path, "-" = stdin
  std::string cal;    // the cal file's path (for messages)
  std::string out;    // the output's path (for messages)
  double rate = 0.0;  // --rate
};

// Opens `a.in` (its header read) and, when opts.dac_correction, the DAC
// correction's state. Returns an error for a missing probe or an unreadable
// input; row errors come from calibrate_csv.
Status open_csv_input(const CsvInputArgs& a, const CalOptions& opts, const CalFile& cal, const DacTable& dac_table,
                      CsvInput* in);

// The same for rows already in memory (an L1 file's series, l1_fgm.h): a
// replay reader over `rows`. REQUIRES: rows outlives `in`.
Status open_rows_input(const std::vector<CsvSample>* rows, const std::string& name, const CalOptions& opts,
                       const CalFile& cal, const DacTable& dac_table, CsvInput* in);

}  // namespace fgmcal
