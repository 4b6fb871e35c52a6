#include "collected_series.h"

#include "fgmcal/spin_tone.h"

namespace fgmcal {

void CollectedSeries::release_samples() {
  for (auto* v : {&t, &x, &y, &z, &cal_time}) std::vector<double>().swap(*v);
  std::vector<PhaseReference>().swap(phase);
  std::vector<uint32_t>().swap(flags);
}

void remove_spin_tone(CollectedSeries& s, DataType type, const CalFile& cal) {
  s.tone_x.assign(s.size(), 0.0);
  s.tone_y.assign(s.size(), 0.0);
  s.tone_mask.assign(s.size(), 0);
  if (s.size() == 0) return;
  remove_spin_tone_exact(s.t, s.x, s.y, type, cal, s.tone_x, s.tone_y, s.tone_mask);
}

}  // namespace fgmcal
