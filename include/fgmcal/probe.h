// The five THEMIS probes: the one place their names are declared.
// Thread-safety: constants and pure functions.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace fgmcal {

inline constexpr std::array<const char*, 5> kProbeNames = {"tha", "thb", "thc", "thd", "the"};
inline constexpr size_t kNumProbes = kProbeNames.size();
inline constexpr int kProbeE = 4;

// The five names as strings (a CLI's allowed values).
inline std::vector<std::string> probe_name_list() {
  return {kProbeNames.begin(), kProbeNames.end()};
}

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

// The mission's name of a probe's cal file, "th?_fgmcal.txt", and its path in
// `dir` (the daemon's calibration.dir, fgm-sim's and apply's --cal-dir).
// REQUIRES: probe < kNumProbes.
inline std::string cal_file_name(size_t probe) {
  return std::string(kProbeNames[probe]) + "_fgmcal.txt";
}
inline std::string cal_file_path(const std::string& dir, size_t probe) {
  return dir + "/" + cal_file_name(probe);
}

}  // namespace fgmcal
