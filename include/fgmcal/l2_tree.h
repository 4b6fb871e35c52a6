// `fgmcal l2 --tree IN --out-tree OUT`: the mission's daily L2 files for every
// probe and day of an L1 tree in the mission's layout (CDF.md section 6):
//   IN/thP/l1/fgm/YYYY/thP_l1_fgm_YYYYMMDD_v??.cdf   the day (the newest version)
//   IN/thP/l1/state/YYYY/thP_l1_state_YYYYMMDD[_v??].cdf   the day and its neighbours
//   IN/thP/l1/fgm/0000/thP_fgmcal.txt                 the probe's cal file
//   IN/thP/l1/fgm/0000/spin_cal/                      spin-harmonic tables (absent: off)
// Each day runs as its own process (the one-day `fgmcal l2`, so a day's
// result does not depend on how it was started: here, by hand or as a Slurm
// array task), `jobs` at a time; a day that fails is reported with its file
// and reason and does not stop the others. A day whose output is newer than
// every one of its inputs is up to date and skipped unless `force`. Memory is
// flat in the number of days: the days are planned one at a time.
// Thread-safety: one call per process (it waits for its children).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "fgmcal/status.h"

namespace fgmcal {

// One day's inputs, found in the tree.
struct L2DayPlan {
  std::string probe, day;          // "tha", "20080310"
  std::string l1;                  // empty: no L1 file that day
  std::vector<std::string> state;  // the day's and its neighbours' state files that exist, in date order
  std::string day_state;           // the day's own state file (its spin axis), empty if none
  std::string cal, spin_cal;       // spin_cal empty: no tables
  std::string out;                 // the L2 file
};

// Finds the inputs of `probe` on `day` (days since 1970-01-01).
L2DayPlan plan_l2_day(const std::string& tree, const std::string& out_tree, const std::string& probe, int64_t day);
// Returns true iff `p.out` exists and is newer than every input.
bool l2_day_up_to_date(const L2DayPlan& p);

struct L2TreeArgs {
  std::string tree, out_tree;
  std::vector<std::string> probes;  // "tha".."the"
  int64_t from = 0, to = 0;         // days since 1970-01-01, inclusive
  unsigned jobs = 1;
  bool force = false;
  // The one-day command before its inputs: the program, "l2" and the
  // calibration options the user gave (passed on unchanged).
  std::vector<std::string> day_command;
  bool tables_from_tree = true;  // pass each probe's spin_cal/ (false: day_command names the tables)
  bool progress = false;         // a progress line on stderr
};

struct L2TreeStats {
  uint64_t written = 0, up_to_date = 0, failed = 0, no_l1 = 0;
};

// Runs every day; failures are reported on stderr as they come. Returns the
// counts, or an error that stopped the run before it began (no tree, no cal
// file of a probe).
Result<L2TreeStats> run_l2_tree(const L2TreeArgs& a);

}  // namespace fgmcal
