// calibrate_csv: the offline pipeline of `fgmcal apply` (CSV in, CSV out).
//
// Streams in fixed batches (constant memory), groups consecutive samples with
// equal acquisition state into kernel runs, and writes
//   time,bx,by,bz,flags,cal_time
// with every number in shortest round-trip form and NaN as "nan".
// Thread-safety: none needed; one call per thread.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>

#include "fgmcal/cal_file.h"
#include "fgmcal/calibrator.h"
#include "fgmcal/csv_samples.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct CsvApplyStats {
  uint64_t samples = 0;
  uint64_t nan_samples = 0;
  uint64_t filter_corrected = 0;
};

// Called after every batch with the running stats (for a progress display).
using ProgressFn = std::function<void(const CsvApplyStats&, uint64_t bytes_read)>;

// Returns the first input error (naming file and line) or an I/O error; the
// caller decides what happens to the partial output.
Status calibrate_csv(const CalFile& cal, const CalOptions& opts, CsvSampleReader& in, std::FILE* out,
                     CsvApplyStats* stats, const ProgressFn& progress);

}  // namespace fgmcal
