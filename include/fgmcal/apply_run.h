// One `fgmcal apply` run over rows (CSV, or an L1 CDF's series): calibrate_csv
// into the output (apply_output.h), the exact spin tone, the products, and
// the summary lines on stderr.
// Thread-safety: one run per thread.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "fgmcal/cal_file.h"
#include "fgmcal/calibrator.h"
#include "fgmcal/csv_apply.h"
#include "fgmcal/csv_input.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/fgm_header.h"
#include "fgmcal/offline_products.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct ApplyRun {
  CalOptions opts;
  const CalFile* cal = nullptr;
  ProductOptions products;
  const SpinHarmonicStep* harmonics = nullptr;  // null: off
  std::string in;                               // the input's name (messages, CDF TEXT)
  std::string generated_by;                     // CDF Generated_by
  std::string spin_harmonics;                   // --spin-harmonics as given (the summary)
  ProgressFn progress;
  std::string probe;  // for CDF names; may be empty for CSV output
};

// --spin-harmonics PATH and --shadows FILE (spin_harmonics.h), opened for a run.
struct SpinHarmonicInput {
  std::unique_ptr<SpinHarmonicSource> source;
  std::unique_ptr<ShadowIntervals> shadows;
  SpinHarmonicStep step;
};
// Errors: a cal file of no known probe (the tables are per probe; `cal_path`
// named), a shadow file that does not load.
Status open_spin_harmonics(const std::string& tables, const std::string& shadows, const CalFile& cal,
                           const std::string& cal_path, SpinHarmonicInput* h);

// Calibrates `in` into `out` (CSV path, "-" or *.cdf). On error nothing is
// left under `out` (stdout: the message says how many samples were written).
Status apply_rows(const ApplyRun& r, CsvInput& in, const std::string& out);

// L1 CDF input (l1_fgm.h): `only` that data type into `out`, or each present
// type into <stem>_<type><ext> (and the spin fits likewise).
// REQUIRES: r.probe names a probe.
Status apply_l1(const ApplyRun& r, const DacTable& dac_table, std::optional<DataType> only, const std::string& out);

}  // namespace fgmcal
