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

}  // namespace fgmcal
