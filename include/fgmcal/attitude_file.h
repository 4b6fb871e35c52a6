// The spin-axis attitude from either file the field has (issue 22, 23 item 4):
// the CSV `time,spinras,spindec` (coordinates.h), or the mission's L1 state
// CDF (th?_l1_state_YYYYMMDD_v01.cdf): th?_spinras and th?_spindec
// (degrees) with their times from the variable's DEPEND_TIME (unix s), else
// th?_state_time; never DEPEND_0 (CDF.md s.2: THEMIS's is virtual). Which
// by content (the CDF magic), not by name. When the state file holds
// th?_spinras_correction / th?_spindec_correction (at their DEPEND_TIME), the
// values are corrected = raw - interpolated correction, held outside its times
// (SPEDAS apply_spinaxis_corrections.pro, pyspedas the same).
// Errors name the file, the variable and the problem.
// Thread-safety: pure functions.
#pragma once

#include <string>

#include "fgmcal/coordinates.h"
#include "fgmcal/status.h"

namespace fgmcal {

Result<Attitude> load_attitude_file(const std::string& path);

}  // namespace fgmcal
