// The mission's L1 state CDF (th?/l1/state/YYYY/th?_l1_state_YYYYMMDD[_v0?].cdf)
// as the spin model reads it (MISSION_PROCESSING.md section 7): per segment
// th?_spin_{tend,spinper,c,phaserr,nspins,npts,maxgap} and, when present,
// {initial_delta_phi,idpu_spinper,segflags} (older files: zeros), timed by
// the segment start times (th?_spin_tend's DEPEND_TIME, else th?_spin_time);
// the same with th?_spin_ecl_ (the eclipse-corrected model); the V03 phase
// correction th?_spin_correction at its own times; the FGM pseudo-DSL offsets
// th?_spin_ecl_fgm_corr_offset / _tend (their start times and ends).
//
// Several files (a day and its neighbours) are merged: records in time
// order, a segment present in two files (the same start time within 1 us)
// counted once.
// Errors name the file and the variable; nothing is half-read.
// Thread-safety: pure functions.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "fgmcal/probe.h"
#include "fgmcal/spin_model.h"
#include "fgmcal/status.h"

namespace fgmcal {

// The spin model's variables of the state files `paths`, merged. `probe`
// ('a'..'e', or 0: whichever probe the first file holds) selects th<probe>_.
// Errors: a file unreadable or not a CDF, the spin variables missing, values
// not numbers, records of unequal counts, files of different probes.
Result<SpinModelInput> read_state_spin_model(const std::vector<std::string>& paths, char probe = 0);

// read_state_spin_model then SpinModel::build. `source` in errors: the files.
Result<SpinModel> load_spin_model(const std::vector<std::string>& paths, const SpinModelOptions& opts, char probe = 0);

// The spin model of every probe that `paths` (state files, or directories
// searched below for *.cdf) hold: files grouped by probe (their name
// th?_l1_state_..., else their variables), each group merged and built as
// load_spin_model does. Probes without files: null. Errors: no state file
// found, or the first file or model that fails (naming it).
using SpinModels = std::array<std::shared_ptr<const SpinModel>, kNumProbes>;
Result<SpinModels> load_spin_models(const std::vector<std::string>& paths, const SpinModelOptions& opts);

}  // namespace fgmcal
