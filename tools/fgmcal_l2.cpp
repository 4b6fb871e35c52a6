// `fgmcal l2` (the mission's daily L2 files), `fgmcal spin-model`, and the
// calibration options every processing command shares (fgmcal_cli.h).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <thread>

#include "fgmcal/apply_run.h"
#include "fgmcal/cal_file.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/iso_time.h"
#include "fgmcal/l1_fgm.h"
#include "fgmcal/l2_day.h"
#include "fgmcal/l2_tree.h"
#include "fgmcal/probe.h"
#include "fgmcal/version.h"
#include "fgmcal_cli.h"

namespace fgmcal::cli {
namespace {

constexpr const char* kStateHelp =
    "L1 state CDF(s) th?_l1_state_YYYYMMDD[_v0?].cdf, repeatable or comma-separated (a day and its neighbours "
    "merged, a segment in two files counted once): the mission's spin model";
constexpr const char* kEclipseHelp =
    "0: the standard spin model (default, as thm_cotrans, pyspedas themis.fgm and L2); 1: the eclipse-corrected "
    "model; 2: 1 plus the FGM offsets (spin fits)";
constexpr const char* kNoCorrectionHelp = "Do not subtract the V03 spin phase correction of the spin model";

}  // namespace

void add_calibration_options(CLI::App* c, CalArgs& a) {
  c->add_option("--profile", a.profile,
                "seed: the document's choices (filter model seed, kr header, no DAC correction). "
                "spedas: the mission's default processing: filter model spedas, kr fixed, dfilt at every "
                "rate, FGE calibrated whatever its mode, cal tokens 14-15 for probe E only, probe E Bz NaN "
                "from 2024-05-25, DAC correction on, spin-tone removal on. Single options below override the profile")
      ->check(CLI::IsMember(kProfileNames.names()))
      ->default_str(a.profile);
  c->add_option("--spin-tone", a.spin_tone,
                "Spin-tone removal of SSL x, y: on (the mission's batch algorithm over the whole input; "
                "the spedas profile's), live (the daemon's causal estimate, to reproduce it), off "
                "(overrides the profile's)")
      ->check(CLI::IsMember(kSpinToneModeNames.names()));
  c->add_option("--filter-model", a.filter_model, "Mfilter model (overrides the profile's)")
      ->check(CLI::IsMember(kFilterModelNames.names()));
  c->add_option("--kr", a.kr,
                "Range factor: header (50000/2^(16+range)) or fixed (25000/2^23) (overrides the profile's)")
      ->check(CLI::IsMember(kKrModeNames.names()));
  c->add_option("--dac-correction", a.dac, "DAC non-linearity correction on|off (overrides the profile's)")
      ->check(CLI::IsMember(kSwitchNames.names()));
  c->add_option("--dac-table", a.dac_table, "DAC tables (default: the built-in deploy/dac/thm_fgm_dac_corrections.txt)")
      ->check(CLI::ExistingFile);
  c->add_option("--spin-harmonics", a.spin_harmonics,
                "Remove the spin harmonics (the mission's last default step; off without it, in every profile): "
                "PATH is one table for every month, or a directory of the mission's monthly files "
                "th?_YYYYMM01_YYYYMMDD_avgdist.txt and th?_default_avgdist.txt (the month's, else the default); "
                "'off' turns it off. Rows and frames need a phase reference (sun_pulse_time or --state)");
  c->add_option("--shadows", a.shadows, "Shadow intervals, CSV start,stop (unix s): spin harmonics not removed there")
      ->check(CLI::ExistingFile);
  c->add_option("--state", a.state, kStateHelp + std::string(": every row's phase and spin period"));
  c->add_option("--eclipse-corrections", a.eclipse_corrections, kEclipseHelp)->check(CLI::Range(0, 2));
  c->add_flag("--no-phase-correction", a.no_phase_correction, kNoCorrectionHelp);
  c->add_option("--averaging-mode", a.averaging_mode, "Header filter mode that marks on-board averaging")
      ->check(CLI::Range(0, 3));
}

CalOptions resolve_options(const CalArgs& a) {
  CalOptions o = options_for_profile(*parse_profile(a.profile));  // CLI11 checked names
  if (!a.filter_model.empty()) o.filter_model = *parse_filter_model(a.filter_model);
  if (!a.kr.empty()) o.kr_mode = *parse_kr_mode(a.kr);
  if (!a.dac.empty()) o.dac_correction = *kSwitchNames.parse(a.dac);
  if (!a.spin_tone.empty()) o.spin_tone = *parse_spin_tone_mode(a.spin_tone);
  o.averaging_mode = a.averaging_mode;
  return o;
}

Result<DacTable> dac_table_of(const CalArgs& a) {
  if (a.dac_table.empty()) return DacTable::builtin();
  return DacTable::load(a.dac_table);
}

int run_spin_model(const SpinModelRequest& r) {
  if (r.at.empty() == r.times_csv.empty()) return usage("spin-model needs exactly one of --at or --times");
  const Status st = print_spin_model(r, stdout, stderr);
  if (st.code() == Status::Code::kInvalidArgument) return usage(st.message());
  return st.is_ok() ? 0 : fail(st.message());
}

CLI::App* add_spin_model_command(CLI::App& app, SpinModelRequest& m) {
  auto* c = app.add_subcommand("spin-model", "Print the mission's spin model from L1 state CDFs at given times");
  c->add_option("--state", m.state, kStateHelp)->required();
  c->add_option("--eclipse-corrections", m.opts.eclipse_level, kEclipseHelp)->check(CLI::Range(0, 2));
  c->add_flag_callback(
      "--no-phase-correction", [&m] { m.opts.phase_correction = false; }, kNoCorrectionHelp);
  c->add_option("--at", m.at, "Times (unix s or ISO-8601 UTC)");
  c->add_option("--times", m.times_csv, "A CSV whose column 'time' holds the times (unix s or ISO)")
      ->check(CLI::ExistingFile);
  return c;
}

CLI::App* add_l2_command(CLI::App& app, L2Args& a) {
  auto* c = app.add_subcommand(
      "l2",
      "Write the mission's daily L2 FGM files thP/l2/fgm/YYYY/thP_l2_fgm_YYYYMMDD_v01.cdf (SPEDAS and pyspedas "
      "load them by name): one L1 day (--in) or every day of a tree (--tree)");
  c->add_option("--cal", a.cal, "Cal file th?_fgmcal.txt (one day; a tree has th?/l1/fgm/0000/th?_fgmcal.txt)")
      ->check(CLI::ExistingFile);
  c->add_option("--in", a.in, "The L1 FGM CDF of one day, th?_l1_fgm_YYYYMMDD_v01.cdf")->check(CLI::ExistingFile);
  c->add_option("--out-tree", a.out_tree, "The root of the L2 tree written")->required();
  c->add_option("--tree", a.tree, "The root of the mission's L1 tree (th?/l1/fgm/YYYY/, th?/l1/state/YYYY/)");
  c->add_option("--probes", a.probes, "Tree: a,b,... or all");
  c->add_option("--from", a.from, "Tree: the first day, YYYY-MM-DD");
  c->add_option("--to", a.to, "Tree: the last day, YYYY-MM-DD");
  c->add_option("-j,--jobs", a.jobs, "Tree: days in parallel (default: the cores)");
  c->add_flag("--force", a.force, "Tree: rewrite days whose output is up to date");
  c->add_flag("--quiet", a.quiet, "No summary lines (the tree's one-day processes)");
  add_calibration_options(c, a);
  return c;
}

namespace {

int run_l2_day(const L2Args& a) {
  if (a.cal.empty() || a.in.empty()) return usage("l2 needs --cal FILE and --in L1.cdf (or --tree)");
  if (a.state.empty()) return usage("l2 needs --state: an L1 day has no phase without the spin model");
  const std::string probe = probe_from_l1_name(a.in);
  CalParseOptions parse;
  parse.probe = probe.empty() ? -1 : probe_index(probe);
  const CalOptions opts = resolve_options(a);
  parse.bz_drift_probe_e_only = opts.bz_drift_probe_e_only;
  auto cal = CalFile::load(a.cal, parse);
  if (!cal.is_ok()) return fail(cal.status().message());
  auto dac = dac_table_of(a);
  if (!dac.is_ok()) return fail(dac.status().message());
  SpinHarmonicInput hin;
  const bool harmonics = !a.spin_harmonics.empty() && a.spin_harmonics != "off";
  if (harmonics)
    if (Status st = open_spin_harmonics(a.spin_harmonics, a.shadows, cal.value(), a.cal, &hin); !st.is_ok())
      return fail(st.message());
  L2DayArgs d;
  d.l1 = a.in;
  d.state = split_list_values(a.state);
  d.out_tree = a.out_tree;
  d.cal = &cal.value();
  d.opts = opts;
  d.dac_table = &dac.value();
  d.harmonics = harmonics ? &hin.step : nullptr;
  d.model_opts = a.model_options();
  d.generated_by = "fgmcal " FGMCAL_VERSION " l2 --profile " + a.profile;
  d.quiet = a.quiet;
  auto out = write_l2_day(d);
  if (!out.is_ok()) return fail(out.status().message());
  if (!a.quiet) std::printf("%s\n", out.value().c_str());
  return 0;
}

// The calibration options as given, for the one-day processes of a tree.
std::vector<std::string> calibration_flags(const L2Args& a) {
  std::vector<std::string> f{"--profile", a.profile};
  for (const auto& [flag, value] :
       {std::pair{"--filter-model", &a.filter_model}, std::pair{"--kr", &a.kr}, std::pair{"--dac-correction", &a.dac},
        std::pair{"--dac-table", &a.dac_table}, std::pair{"--spin-tone", &a.spin_tone},
        std::pair{"--spin-harmonics", &a.spin_harmonics}, std::pair{"--shadows", &a.shadows}})
    if (!value->empty()) f.insert(f.end(), {flag, *value});
  f.insert(f.end(), {"--eclipse-corrections", std::to_string(a.eclipse_corrections), "--averaging-mode",
                     std::to_string(a.averaging_mode)});
  if (a.no_phase_correction) f.push_back("--no-phase-correction");
  return f;
}

Result<int64_t> day_arg(const std::string& s, const char* flag) {
  const auto t = parse_iso_time(s + "T00:00:00Z");
  if (s.size() != 10 || !t) return Status::invalid_argument(std::string(flag) + " '" + s + "' is not YYYY-MM-DD");
  return static_cast<int64_t>(std::floor(*t / 86400.0));
}

int run_l2_tree(const L2Args& a, const char* argv0) {
  if (!a.cal.empty() || !a.in.empty() || !a.state.empty())
    return usage("l2 --tree finds each day's --cal, --in and --state in the tree; give none of them");
  if (a.from.empty() || a.to.empty()) return usage("l2 --tree needs --from YYYY-MM-DD and --to YYYY-MM-DD");
  L2TreeArgs t;
  t.tree = a.tree;
  t.out_tree = a.out_tree;
  for (const std::string& p : split_list_values({a.probes})) {
    if (p == "all") {
      t.probes.assign(kProbeNames.begin(), kProbeNames.end());
      continue;
    }
    const std::string name = p.size() == 1 ? "th" + p : p;
    if (probe_index(name) < 0) return usage("--probes: '" + p + "' is not a probe (a..e, tha..the or all)");
    t.probes.push_back(name);
  }
  auto from = day_arg(a.from, "--from"), to = day_arg(a.to, "--to");
  if (!from.is_ok()) return usage(from.status().message());
  if (!to.is_ok()) return usage(to.status().message());
  t.from = from.value();
  t.to = to.value();
  t.jobs = a.jobs ? a.jobs : std::max(1u, std::thread::hardware_concurrency());
  t.force = a.force;
  std::error_code ec;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  t.day_command = {ec ? std::string(argv0) : self, "l2", "--quiet"};
  const std::vector<std::string> flags = calibration_flags(a);
  t.day_command.insert(t.day_command.end(), flags.begin(), flags.end());
  t.tables_from_tree = a.spin_harmonics.empty();
  t.progress = isatty(STDERR_FILENO) != 0;
  auto st = fgmcal::run_l2_tree(t);
  if (!st.is_ok()) return fail(st.status().message());
  const L2TreeStats& s = st.value();
  std::fprintf(stderr, "fgmcal l2: %llu written, %llu up to date, %llu failed, %llu without L1 (%s .. %s)\n",
               static_cast<unsigned long long>(s.written), static_cast<unsigned long long>(s.up_to_date),
               static_cast<unsigned long long>(s.failed), static_cast<unsigned long long>(s.no_l1), a.from.c_str(),
               a.to.c_str());
  return s.failed ? kExitRuntime : 0;
}

}  // namespace

int run_l2(const L2Args& a, const char* argv0) {
  if (!a.tree.empty()) return run_l2_tree(a, argv0);
  return run_l2_day(a);
}

}  // namespace fgmcal::cli
