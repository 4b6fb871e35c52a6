// The mission's daily L2 FGM file (CDF.md section 6): one L1 day through the
// pipeline of `fgmcal apply` into
//   ROOT/thP/l2/fgm/YYYY/thP_l2_fgm_YYYYMMDD_v01.cdf
// that SPEDAS (thm_load_fgm) and pyspedas (themis.fgm) load by name. One file
// holds every data type present, thP_fg{l,h,e}_{ssl,dsl,gse,gsm,btotal} with
// their _time (DEPEND_TIME), _epoch (TT2000, DEPEND_0), _flags, _cal_time
// (l2_cdf.h), and the spin fits of FGL, the continuous type, as thP_fgs_{dsl,
// gse,gsm,btotal,a,sigma,npoints} (spin_fit_cdf.h). Logical_file_id is the
// file's stem, Parents the input CDFs (ISTP: "CDF>" and their stems). The values are those of `fgmcal apply
// --state S... --attitude S --coordinates ssl,dsl,gse,gsm --spin-fits` with
// the same options, bit for bit: the same functions produce them.
// The file is written as <path>.part and renamed when complete.
// Thread-safety: one call per thread.
#pragma once

#include <string>
#include <vector>

#include "fgmcal/apply_run.h"
#include "fgmcal/cal_file.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/l2_cdf.h"
#include "fgmcal/spin_model.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct L2DayArgs {
  std::string l1;                  // th?_l1_fgm_YYYYMMDD_v01.cdf
  std::vector<std::string> state;  // the day's state file and its neighbours (the spin model)
  std::string attitude;            // the state file of the spin axis (empty: the first of `state`)
  std::string out_tree;            // ROOT
  const CalFile* cal = nullptr;
  CalOptions opts;
  const DacTable* dac_table = nullptr;          // nullptr: the built-in table
  const SpinHarmonicStep* harmonics = nullptr;  // nullptr: off
  SpinModelOptions model_opts;
  std::string generated_by;
  bool quiet = false;  // no per-type summary lines on stderr
};

// The L1 day's date as YYYYMMDD from its name (th?_l1_fgm_YYYYMMDD...), or "".
std::string l1_day_of_name(const std::string& path);

// Writes the day's file; returns its path. Errors name the input and the
// reason; nothing is left under the name on error.
// REQUIRES: a.cal set; a.state not empty.
Result<std::string> write_l2_day(const L2DayArgs& a);

}  // namespace fgmcal
