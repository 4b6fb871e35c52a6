// One `fgmcal apply` run over rows (CSV, or an L1 CDF's series): calibrate_csv
// into the output (apply_output.h), the exact spin tone, the products, and
// the summary lines on stderr.
// Thread-safety: one run per thread.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fgmcal/cal_file.h"
#include "fgmcal/calibrator.h"
#include "fgmcal/csv_apply.h"
#include "fgmcal/csv_input.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/fgm_header.h"
#include "fgmcal/l2_cdf.h"
#include "fgmcal/offline_products.h"
#include "fgmcal/spin_harmonic_source.h"
#include "fgmcal/spin_model.h"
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
  // --state: the spin model, every row's phase reference (null: the rows' own).
  std::shared_ptr<const SpinModel> spin_model;
  std::string state_files;  // the files it came from (the summary)
  bool l1_input = false;    // an L1 CDF (which carries no phase of its own)
  // The rows into this CDF, which the caller owns and closes (the daily L2 file, l2_day.h).
  L2CdfWriter* shared_cdf = nullptr;
  bool quiet = false;  // no summary lines on stderr
};

// --spin-harmonics PATH and --shadows FILE (spin_harmonic_source.h), opened for a run.
struct SpinHarmonicInput {
  std::unique_ptr<SpinHarmonicSource> source;
  std::unique_ptr<ShadowIntervals> shadows;
  SpinHarmonicStep step;
};
// Errors: a cal file of no known probe (the tables are per probe; `cal_path`
// named), a shadow file that does not load.
Status open_spin_harmonics(const std::string& tables, const std::string& shadows, const CalFile& cal,
                           const std::string& cal_path, SpinHarmonicInput* h);

// --state: loads the spin model of the files in `state` (repeatable values,
// comma lists) for run->probe and makes it the run's phase reference; its
// eclipses become the shadows of `harmonics` (may be null) unless it has its
// own. No files: nothing changes. Errors name the file and the variable.
Status attach_spin_model(const std::vector<std::string>& state, const SpinModelOptions& opts,
                         SpinHarmonicInput* harmonics, ApplyRun* run);

// Calibrates `in` into `out` (CSV path, "-" or *.cdf). On error nothing is
// left under `out` (stdout: the message says how many samples were written).
Status apply_rows(const ApplyRun& r, CsvInput& in, const std::string& out);

// L1 CDF input (l1_fgm.h): `only` that data type into `out`, or each present
// type into <stem>_<type><ext> (and the spin fits likewise).
// REQUIRES: r.probe names a probe.
Status apply_l1(const ApplyRun& r, const DacTable& dac_table, std::optional<DataType> only, const std::string& out);

}  // namespace fgmcal
