// SequenceTracker: the source's packet counter per probe. Fed only with
// accepted frames (a rejected frame must not move it), by fgmcald's receiver
// and by `fgmcal apply` on recordings alike, so both see the same gaps and
// the same source restarts (which restart the DAC correction's series).
// Thread-safety: one owner thread.
#pragma once

#include <array>
#include <cstdint>

#include "fgmcal/probe.h"

namespace fgmcal {

class SequenceTracker {
 public:
  struct Event {
    uint64_t missing = 0;  // frames skipped by the counter (a gap)
    bool reset = false;    // the counter went backwards or repeated: the source restarted
  };
  // REQUIRES: probe < kNumProbes.
  Event note(size_t probe, uint64_t seq) {
    Event e;
    if (have_[probe]) {
      if (seq > last_[probe] + 1)
        e.missing = seq - last_[probe] - 1;
      else if (seq <= last_[probe])
        e.reset = true;
    }
    have_[probe] = true;
    last_[probe] = seq;
    return e;
  }

 private:
  std::array<bool, kNumProbes> have_{};
  std::array<uint64_t, kNumProbes> last_{};
};

}  // namespace fgmcal
