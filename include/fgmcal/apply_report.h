// The summary lines `fgmcal apply` prints to stderr after a CSV run: what
// each step did, counted (the calibration, the spin harmonics, the products).
// Thread-safety: none needed.
#pragma once

#include <string>

#include "fgmcal/cal_math.h"
#include "fgmcal/csv_apply.h"
#include "fgmcal/offline_products.h"

namespace fgmcal {

void print_summary(const CalOptions& opts, const CsvApplyStats& stats);
// `spin_harmonics`: the --spin-harmonics argument ("" or "off": the step is off).
void print_harmonics(const std::string& spin_harmonics, const CsvApplyStats& s);
void print_products(const ProductOptions& o, const ProductStats& s);
// Where the rows' phase and spin period came from: the spin model of
// `state_files` (rows far outside it counted), or, for an L1 input without
// one, that nothing needing a phase ran and Mfilter took the cal file's period.
void print_phase_source(const std::string& state_files, bool l1_input, const CsvApplyStats& s);

}  // namespace fgmcal
