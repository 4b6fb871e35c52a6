// The five THEMIS probes: the one place their names are declared.
// Thread-safety: constants and pure functions.
#pragma once

#include <array>
#include <cstddef>
#include <string_view>

namespace fgmcal {

inline constexpr std::array<const char*, 5> kProbeNames = {"tha", "thb", "thc", "thd", "the"};
inline constexpr size_t kNumProbes = kProbeNames.size();
inline constexpr int kProbeE = 4;

// Index of "tha".."the", or -1.
inline int probe_index(std::string_view name) {
  for (size_t i = 0; i < kNumProbes; ++i)
    if (name == kProbeNames[i]) return static_cast<int>(i);
  return -1;
}

// The probe a mission cal file is for, from its base name "th?_fgmcal..."
// (th?_fgmcal.txt in the mission's archive), or -1 when the name does not say.
inline int probe_from_cal_file_name(std::string_view path) {
  const size_t slash = path.find_last_of('/');
  const std::string_view base = slash == std::string_view::npos ? path : path.substr(slash + 1);
  if (base.size() < 10 || base.substr(3, 7) != "_fgmcal") return -1;
  return probe_index(base.substr(0, 3));
}

}  // namespace fgmcal
