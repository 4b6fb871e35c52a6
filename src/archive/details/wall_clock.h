// The wall clock as unix seconds (datasets' `modified`, HAPI's live stopDate).
// Private to the archive.
#pragma once

#include <chrono>

namespace fgmcal::details {

inline double wall_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace fgmcal::details
