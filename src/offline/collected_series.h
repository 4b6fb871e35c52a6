// One series (a data type of a CSV, a probe and data type of a recording)
// collected whole for the batch steps of the mission's processing, which
// need the future (the exact spin-tone removal now, spin harmonics next).
// Both offline inputs collect into this type and run each step through the
// functions below, so a step is written once.
#pragma once

#include <cstdint>
#include <vector>

#include "fgmcal/cal_file.h"
#include "fgmcal/fgm_header.h"
#include "fgmcal/phase_reference.h"

namespace fgmcal {

struct CollectedSeries {
  // The calibrated samples in input order. The columns a path does not need
  // stay empty (recordings keep their rows in the frames and collect t, x, y).
  std::vector<double> t, x, y, z, cal_time;
  std::vector<PhaseReference> phase;
  std::vector<uint32_t> flags;
  // Filled by remove_spin_tone: what was subtracted and where.
  std::vector<double> tone_x, tone_y;
  std::vector<uint8_t> tone_mask;

  size_t size() const { return t.size(); }
  // Drops t, x, y (and the rest), keeping what the batch steps produced.
  void release_samples();
};

// The mission's exact spin-tone removal over the whole series: x, y are
// corrected in place and tone_x, tone_y, tone_mask filled.
void remove_spin_tone(CollectedSeries& s, DataType type, const CalFile& cal);

}  // namespace fgmcal
