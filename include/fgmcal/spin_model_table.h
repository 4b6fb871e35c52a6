// `fgmcal spin-model`: the spin model (spin_model.h) at given times as CSV,
//   time,spin_phase,spin_period,last_sun_pulse,spin_count,segflags,eclipse_delta_phi
// (phase in degrees in [0, 360) after the V03 correction when on, times unix s,
// every number in shortest round-trip form), the tool a user checks the model with.
// Thread-safety: pure functions.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "fgmcal/spin_model.h"
#include "fgmcal/status.h"

namespace fgmcal {

inline constexpr const char* kSpinModelHeader =
    "time,spin_phase,spin_period,last_sun_pulse,spin_count,segflags,eclipse_delta_phi";

// A time given on the command line or in a CSV: unix seconds or ISO-8601 UTC.
// Returns nullopt-like failure as a Status naming `where`.
Result<double> parse_time_arg(std::string_view text, const std::string& where);

// The column `time` of a CSV file (header row first; unix s or ISO). Errors
// name path:line and the reason.
Result<std::vector<double>> read_times_csv(const std::string& path);

// Writes the header and one row per time to `out`. Returns an I/O error.
Status write_spin_model_table(const SpinModel& model, const std::vector<double>& times, std::FILE* out);

// Every value of a repeatable option, its comma-separated items split (empty items dropped).
std::vector<std::string> split_list_values(const std::vector<std::string>& values);

// What `fgmcal spin-model` was asked.
struct SpinModelRequest {
  std::vector<std::string> state;  // --state values (comma lists allowed)
  std::vector<std::string> at;     // --at values
  std::string times_csv;           // --times
  SpinModelOptions opts;
};

// Loads the model, reads the times, warns once on `err` of times more than an
// hour outside the model, and writes the table to `out`. Errors: a bad time
// given with --at (kInvalidArgument: a usage error), a bad state or times
// file (naming it), a write error.
Status print_spin_model(const SpinModelRequest& r, std::FILE* out, std::FILE* err);

}  // namespace fgmcal
