#include "fgmcal/apply_report.h"

#include <cstdio>

namespace fgmcal {

void print_summary(const CalOptions& opts, const CsvApplyStats& stats) {
  std::fprintf(stderr,
               "fgmcal apply: profile %s: %llu samples calibrated (%llu NaN for non-standard mode, %llu "
               "filter-corrected, %llu DAC-corrected in %llu jumps, %llu probe-E Bz unavailable, %llu spin-tone "
               "corrected (%s))\n",
               profile_name(opts.profile), static_cast<unsigned long long>(stats.samples),
               static_cast<unsigned long long>(stats.nan_samples),
               static_cast<unsigned long long>(stats.filter_corrected),
               static_cast<unsigned long long>(stats.dac_corrected), static_cast<unsigned long long>(stats.dac_jumps),
               static_cast<unsigned long long>(stats.bz_unavailable),
               static_cast<unsigned long long>(stats.spin_tone_corrected), spin_tone_mode_name(opts.spin_tone));
  if (stats.missing_counts) {
    std::fprintf(
        stderr, "fgmcal apply: warning: %llu rows had an empty or NaN count; they are NaN in the output (flag bit 9)\n",
        static_cast<unsigned long long>(stats.missing_counts));
  }
  if (stats.time_backwards) {
    std::fprintf(stderr,
                 "fgmcal apply: warning: %llu rows are earlier than the previous row of their data type (time "
                 "going backwards); they were calibrated with the record in force at their own time\n",
                 static_cast<unsigned long long>(stats.time_backwards));
  }
}

void print_harmonics(const std::string& spin_harmonics, const CsvApplyStats& s) {
  if (spin_harmonics.empty() || spin_harmonics == "off") {
    std::fprintf(stderr, "fgmcal apply: spin harmonics off (%s)\n",
                 spin_harmonics.empty() ? "no --spin-harmonics PATH" : "--spin-harmonics off");
    return;
  }
  std::fprintf(stderr,
               "fgmcal apply: spin harmonics from %s: %llu rows corrected, %llu without a phase reference (flag bit "
               "11), %llu in shadow\n",
               spin_harmonics.c_str(), static_cast<unsigned long long>(s.harmonics_corrected),
               static_cast<unsigned long long>(s.harmonics_no_phase),
               static_cast<unsigned long long>(s.harmonics_shadow));
}

void print_products(const ProductOptions& o, const ProductStats& s) {
  if (!o.any()) return;
  if (s.no_phase)
    std::fprintf(stderr,
                 "fgmcal apply: %llu rows without a phase reference (sun_pulse_time): no DSL, GSE, GSM or "
                 "spin fit for them\n",
                 static_cast<unsigned long long>(s.no_phase));
  if (s.beyond_attitude)
    std::fprintf(stderr,
                 "fgmcal apply: warning: %llu rows outside the attitude's span: GSE/GSM extrapolated "
                 "linearly from its first or last two rows, as SPEDAS does\n",
                 static_cast<unsigned long long>(s.beyond_attitude));
  for (const std::string& f : s.files) std::fprintf(stderr, "fgmcal apply: spin fits written to %s\n", f.c_str());
  if (o.spin_fits())
    std::fprintf(stderr, "fgmcal apply: %llu spins, %llu with a fit\n", static_cast<unsigned long long>(s.spins),
                 static_cast<unsigned long long>(s.fitted));
}

void print_phase_source(const std::string& state_files, bool l1_input, const CsvApplyStats& s) {
  if (!state_files.empty()) {
    std::fprintf(stderr,
                 "fgmcal apply: phase reference and spin period of every row from the spin model of %s (the rows' "
                 "own sun_pulse_time and spin_period, if any, not used)\n",
                 state_files.c_str());
    if (s.beyond_spin_model)
      std::fprintf(stderr,
                   "fgmcal apply: warning: %llu rows more than 1 h outside the spin model: extrapolated as SPEDAS "
                   "does\n",
                   static_cast<unsigned long long>(s.beyond_spin_model));
    return;
  }
  if (!l1_input) return;
  std::fprintf(stderr,
               "fgmcal apply: an L1 file carries no phase and no --state was given: no DSL, GSE, GSM, spin fits or "
               "spin harmonics for its %llu rows, and Mfilter took the cal file's spin period "
               "(--state th?_l1_state_YYYYMMDD.cdf gives the mission's spin model)\n",
               static_cast<unsigned long long>(s.samples));
}

}  // namespace fgmcal
