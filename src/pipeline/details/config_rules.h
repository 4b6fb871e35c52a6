// The rules of fgmcald's configuration that both its readers apply: the
// config file (daemon_config.cpp) and the flags over it (daemon_flags.cpp).
#pragma once

#include "fgmcal/daemon_config.h"

namespace fgmcal::details {

// The daemon cannot wait for the future the exact removal needs: a profile's
// exact spin-tone removal runs as the live estimate here.
inline void live_spin_tone_only(DaemonConfig& c) {
  if (c.cal.spin_tone == SpinToneMode::kExact) c.cal.spin_tone = SpinToneMode::kLive;
}

}  // namespace fgmcal::details
