// What the subcommands of `fgmcal` share (tools/fgmcal.cpp: build, apply,
// check; tools/fgmcal_l2.cpp: l2, spin-model): the error exits, the options
// of the calibration every processing command takes (declared once, so
// `apply` and `l2` accept the same flags with the same meaning), and the
// commands of the second file.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "fgmcal/cal_math.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/spin_model_table.h"

namespace fgmcal::cli {

inline int fail(const std::string& msg) {
  std::fprintf(stderr, "fgmcal: error: %s\n", msg.c_str());
  return kExitRuntime;
}

inline int usage(const std::string& msg) {
  std::fprintf(stderr, "fgmcal: error: %s (see --help)\n", msg.c_str());
  return kExitUsage;
}

// --profile and the single options over it, the DAC table, the spin
// harmonics, the spin model.
struct CalArgs {
  std::string profile = "seed", filter_model, kr, dac, dac_table, spin_tone, spin_harmonics, shadows;
  std::vector<std::string> state;
  int eclipse_corrections = 0;
  bool no_phase_correction = false;
  unsigned averaging_mode = 2;
  SpinModelOptions model_options() const { return {eclipse_corrections, !no_phase_correction}; }
};
void add_calibration_options(CLI::App* c, CalArgs& a);
// The profile first, then every single option given explicitly over it.
CalOptions resolve_options(const CalArgs& a);
// --dac-table: that file, else the built-in table.
Result<DacTable> dac_table_of(const CalArgs& a);

CLI::App* add_spin_model_command(CLI::App& app, SpinModelRequest& m);
int run_spin_model(const SpinModelRequest& r);

// `fgmcal l2`: one day (--in) or a tree (--tree).
struct L2Args : CalArgs {
  L2Args() { profile = "spedas"; }  // the mission's processing by default
  std::string cal, in, out_tree, tree, probes = "all", from, to;
  unsigned jobs = 0;  // 0: the cores
  bool force = false, quiet = false;
};
CLI::App* add_l2_command(CLI::App& app, L2Args& a);
int run_l2(const L2Args& a, const char* argv0);

}  // namespace fgmcal::cli
