// fgmcal: create cal files from pre-flight components and calibrate recorded
// samples offline. A thin shell over fgmcal::core and fgmcal::io.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fgmcal/apply_output.h"
#include "fgmcal/apply_report.h"
#include "fgmcal/apply_run.h"
#include "fgmcal/attitude_file.h"
#include "fgmcal/cal_file.h"
#include "fgmcal/cdf.h"
#include "fgmcal/components_toml.h"
#include "fgmcal/csv_apply.h"
#include "fgmcal/csv_input.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/iso_time.h"
#include "fgmcal/l1_fgm.h"
#include "fgmcal/offline_products.h"
#include "fgmcal/spin_harmonic_source.h"
#include "fgmcal/spin_model_table.h"
#include "fgmcal/version.h"
#include "fgmcal_cli.h"
#if FGMCAL_WITH_RECORDINGS
#include "fgmcal/recording.h"
#include "fgmcal/recording_apply.h"
#endif

namespace {

using namespace fgmcal::cli;

struct BuildArgs {
  std::string components, boom = "deployed", time, out = "-";
  std::vector<std::string> sets, overlays;
};

int run_build(const BuildArgs& a) {
  fgmcal::ComponentSources src;
  src.path = a.components;
  src.overlays = a.overlays;
  src.sets = a.sets;
  src.boom = a.boom == "stowed" ? fgmcal::Boom::kStowed : fgmcal::Boom::kDeployed;
  if (!a.time.empty()) {
    const auto t = fgmcal::parse_iso_time(a.time);
    if (!t) return fail("--time '" + a.time + "' is not an ISO time (YYYY-MM-DDThh:mm:ss[.sss]Z)");
    src.has_time = true;
    src.time = *t;
  }
  auto built = fgmcal::built_cal_record_text(src, "fgmcal " FGMCAL_VERSION);
  if (!built.is_ok()) return fail(built.status().message());
  const std::string& text = built.value();
  if (a.out == "-") {
    std::fputs(text.c_str(), stdout);
    return 0;
  }
  std::FILE* f = std::fopen(a.out.c_str(), "wb");
  if (!f) return fail(a.out + ": cannot open for writing: " + std::strerror(errno));
  const bool ok = std::fputs(text.c_str(), f) >= 0;
  if (std::fclose(f) != 0 || !ok) return fail(a.out + ": write failed: " + std::strerror(errno));
  return 0;
}

struct ApplyArgs : CalArgs {
  std::string cal, cal_dir, in, out, probe, out_format;
  std::string coordinates = "ssl", attitude, spin_fits, datatype;
  double rate = 0.0;
};

// --coordinates, --attitude and --spin-fits (offline_products.h), with what the products' files record.
fgmcal::Result<fgmcal::ProductOptions> product_options(const ApplyArgs& a) {
  auto p = fgmcal::product_options(a.coordinates, a.attitude, a.spin_fits);
  if (!p.is_ok()) return p;
  p.value().probe = a.probe;
  p.value().source = a.in;
  p.value().generated_by = "fgmcal " FGMCAL_VERSION " apply --profile " + a.profile;
  return p;
}

#if FGMCAL_WITH_RECORDINGS
// Recording input: every frame through the daemon's own functions.
int run_apply_recording(const ApplyArgs& a, const fgmcal::CalOptions& opts, const fgmcal::DacTable& dac_table,
                        int probe, const fgmcal::ProductOptions& products, bool harmonics) {
  fgmcal::RecordingApplyArgs r;
  r.in = a.in;
  r.out = a.out;
  r.cal_file = a.cal;
  r.cal_dir = a.cal_dir;
  r.out_recording = a.out_format == "recording" ||
                    (a.out_format.empty() && a.out.size() > 7 && a.out.substr(a.out.size() - 7) == ".fgmrec");
  r.opts = opts;
  r.dac_table = &dac_table;
  r.probe = probe;
  r.products = products;
  r.state = fgmcal::split_list_values(a.state);
  r.spin_model_opts = {a.eclipse_corrections, !a.no_phase_correction};
  std::unique_ptr<fgmcal::ShadowIntervals> shadows;
  if (harmonics) {
    r.spin_harmonics = a.spin_harmonics;
    if (!a.shadows.empty()) {
      auto s = fgmcal::load_shadow_intervals(a.shadows);
      if (!s.is_ok()) return fail(s.status().message());
      shadows = std::make_unique<fgmcal::ShadowIntervals>(std::move(s.value()));
      r.shadows = shadows.get();
    }
  }
  fgmcal::ProductStats pstats;
  const fgmcal::Status st = fgmcal::apply_recording(r, &pstats);
  if (!st.is_ok()) return fail(st.message() + "; no output written to " + a.out);
  fgmcal::print_products(products, pstats);
  return 0;
}
#endif

// On a terminal: a progress line at most every 250 ms.
fgmcal::ProgressFn progress_line() {
  if (isatty(STDERR_FILENO) == 0) return {};
  const auto t0 = std::chrono::steady_clock::now();
  return [t0, last = t0](const fgmcal::CsvApplyStats& s, uint64_t bytes) mutable {
    const auto now = std::chrono::steady_clock::now();
    if (now - last < std::chrono::milliseconds(250)) return;
    last = now;
    const double secs = std::chrono::duration<double>(now - t0).count();
    std::fprintf(stderr, "\rfgmcal apply: %llu samples, %.1f MB read, %.0f samples/s   ",
                 static_cast<unsigned long long>(s.samples), bytes / 1e6, s.samples / (secs > 0 ? secs : 1));
  };
}

int run_apply(const ApplyArgs& a) {
  if (a.cal.empty() == a.cal_dir.empty()) return usage("apply needs exactly one of --cal FILE or --cal-dir DIR");
  const fgmcal::CalOptions opts = resolve_options(a);
  auto dac = dac_table_of(a);
  if (!dac.is_ok()) return fail(dac.status().message());
  const fgmcal::DacTable& dac_table = dac.value();
  const bool l1 = a.in != "-" && fgmcal::cdf::file_looks_like_cdf(a.in);
  // A file named *.cdf whose first bytes are not a CDF's is a broken CDF, not a CSV (issue 37).
  if (!l1 && a.in != "-" && fgmcal::is_cdf_path(a.in))
    return fail(a.in + ": not a CDF file (its first bytes are not a CDF's magic number); no output written to " +
                a.out);
  // An L1 file's name gives the probe when --probe does not.
  const std::string probe = !a.probe.empty() ? a.probe : l1 ? fgmcal::probe_from_l1_name(a.in) : std::string();
  fgmcal::CalParseOptions parse_opts;
  parse_opts.probe = probe.empty() ? -1 : fgmcal::probe_index(probe);
  parse_opts.bz_drift_probe_e_only = opts.bz_drift_probe_e_only;
  auto products = product_options(a);
  if (!products.is_ok()) return fail(products.status().message());
  const bool harmonics = !a.spin_harmonics.empty() && a.spin_harmonics != "off";
#if FGMCAL_WITH_RECORDINGS
  if (a.in != "-" && fgmcal::is_recording_file(a.in)) {
    if (fgmcal::is_cdf_path(a.out)) return usage("CDF output is for CSV and L1 CDF input, not recordings");
    return run_apply_recording(a, opts, dac_table, parse_opts.probe, products.value(), harmonics);
  }
#endif
  if (a.cal.empty()) return usage("--cal-dir is for recordings; CSV and CDF input need --cal FILE");
  auto cal = fgmcal::CalFile::load(a.cal, parse_opts);
  if (!cal.is_ok()) return fail(cal.status().message());
  fgmcal::SpinHarmonicInput hin;
  if (harmonics) {
    if (auto st = fgmcal::open_spin_harmonics(a.spin_harmonics, a.shadows, cal.value(), a.cal, &hin); !st.is_ok())
      return fail(st.message());
  }
  const int cal_probe = cal.value().probe();
  fgmcal::ApplyRun run{opts,
                       &cal.value(),
                       products.value(),
                       harmonics ? &hin.step : nullptr,
                       a.in,
                       "fgmcal " FGMCAL_VERSION " apply --profile " + a.profile,
                       a.spin_harmonics,
                       progress_line(),
                       cal_probe >= 0 ? fgmcal::kProbeNames[static_cast<size_t>(cal_probe)] : probe,
                       {},
                       {},
                       false};
  run.products.probe = run.probe;
  if (fgmcal::Status st = fgmcal::attach_spin_model(a.state, {a.eclipse_corrections, !a.no_phase_correction},
                                                    harmonics ? &hin : nullptr, &run);
      !st.is_ok())
    return fail(st.message() + "; no output written to " + a.out);
  if (l1) {
    if (run.probe.empty())
      return usage(a.in + ": name the probe: an L1 file th?_l1_fgm_*.cdf, a cal file th?_fgmcal.txt or --probe");
    const auto only = a.datatype.empty() ? std::nullopt : fgmcal::parse_data_type(a.datatype);
    if (!only && a.out == "-") return usage("stdout takes one data type: pass --datatype fgl|fgh|fge");
    const fgmcal::Status st = fgmcal::apply_l1(run, dac_table, only, a.out);
    return st.is_ok() ? 0 : fail(st.message());
  }
  if (!a.datatype.empty()) return usage("--datatype is for L1 CDF input");
  fgmcal::CsvInput in;
  if (auto st = fgmcal::open_csv_input({a.in, a.cal, a.out, a.rate}, opts, cal.value(), dac_table, &in); !st.is_ok())
    return fail(st.message());
  const fgmcal::Status st = fgmcal::apply_rows(run, in, a.out);
  return st.is_ok() ? 0 : fail(st.message());
}

int run_check(const std::string& path) {
  auto cal = fgmcal::CalFile::load(path);
  if (!cal.is_ok()) return fail(cal.status().message());
  const auto& f = cal.value();
  std::printf("%s: %zu records, %s .. %s\n", path.c_str(), f.size(), fgmcal::format_iso_time(f[0].time).c_str(),
              fgmcal::format_iso_time(f[f.size() - 1].time).c_str());
  return 0;
}

CLI::App* add_apply_command(CLI::App& app, ApplyArgs& a) {
  auto* apply = app.add_subcommand("apply", "Calibrate raw samples (CSV) into nT in SSL");
  apply->add_option("--cal", a.cal, "Cal file (th?_fgmcal.txt)")->check(CLI::ExistingFile);
  apply->add_option("--cal-dir", a.cal_dir, "Directory of th?_fgmcal.txt (recordings with several probes)")
      ->check(CLI::ExistingDirectory);
  apply
      ->add_option("--in", a.in,
                   "Raw CSV (time,b1,b2,b3[,datatype,rate_hz,range,mode,filter,spin_period]), a raw recording, "
                   "or the mission's L1 FGM CDF th?_l1_fgm_YYYYMMDD_v01.cdf (by content; probe from the name or "
                   "--probe; each packet's header applied to its samples as thm_cal_fgm does)")
      ->required();
  apply
      ->add_option("--out", a.out,
                   "SSL CSV ('-' = stdout); *.cdf: an ISTP CDF with the mission's L2 names (thP_D_ssl, _dsl, "
                   "_gse, _gsm, _btotal, _time, _epoch, _flags, _cal_time); a recording (*.fgmrec) for recording "
                   "input. L1 input without --datatype: one output per data type, <stem>_<type><ext>")
      ->required();
  apply->add_option("--out-format", a.out_format, "For recording input: csv or recording (default: by extension)")
      ->check(CLI::IsMember({"csv", "recording"}));
  add_calibration_options(apply, a);
  apply->add_option("--probe", a.probe, "Probe of --cal when its name is not th?_fgmcal.txt")
      ->check(CLI::IsMember(fgmcal::probe_name_list()));
  apply->add_option("--datatype", a.datatype, "L1 CDF input: calibrate only this data type (output named as --out)")
      ->check(CLI::IsMember(fgmcal::kDataTypeNames.names()));
  apply->add_option("--rate", a.rate, "Sample rate for fgl rows without rate_hz (Hz)")->check(CLI::PositiveNumber);
  apply
      ->add_option("--coordinates", a.coordinates,
                   "Also write the vector in these systems, comma-separated from ssl,dsl,gse,gsm (default ssl): "
                   "columns bx_dsl,by_dsl,bz_dsl / bx_gse,... / bx_gsm,... after the others. DSL needs a phase "
                   "reference per row (CSV column sun_pulse_time; recordings carry it), NaN without; GSE and GSM "
                   "need --attitude")
      ->default_str("ssl");
  apply
      ->add_option("--attitude", a.attitude,
                   "Spin-axis attitude CSV time,spinras,spindec (unix s or ISO; degrees, GEI of date) for GSE/GSM")
      ->check(CLI::ExistingFile);
  apply->add_option("--spin-fits", a.spin_fits,
                    "Write the spin fits (the mission's ground fit, one row per spin) to this CSV: "
                    "time,bx,by,bz,a,sigma,npoints (bx,by,bz in DSL), then GSE/GSM columns as --coordinates asks; "
                    "*.cdf: an ISTP CDF (thP_fgs_dsl, _gse, _gsm, _btotal, _time, _epoch, _a, _sigma, _npoints); "
                    "a further series goes to <name>_<series>.csv (.cdf)");
  return apply;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fgmcal " FGMCAL_VERSION ": THEMIS FGM calibration (THM_SOC_113) - build cal files, calibrate samples"};
  app.require_subcommand(1);
  app.set_version_flag("--version", FGMCAL_VERSION);

  BuildArgs b;
  auto* build = app.add_subcommand("build", "Compose a cal record from pre-flight components and print it");
  build->add_option("--components", b.components, "Component file (deploy/preflight/th?.toml)")
      ->required()
      ->check(CLI::ExistingFile);
  build->add_option("--boom", b.boom, "Boom state")->check(CLI::IsMember({"stowed", "deployed"}));
  build->add_option("--time", b.time, "Record time, ISO UTC (default: the file's `time`)");
  build->add_option("--set", b.sets, "Override a component: KEY=TOML value (e.g. ofgm.z=-4)");
  build->add_option("--overlay", b.overlays, "TOML file merged over the components")->check(CLI::ExistingFile);
  build->add_option("--out", b.out, "Output file ('-' = stdout)");

  ApplyArgs a;
  auto* apply = add_apply_command(app, a);

  std::string check_path;
  auto* check = app.add_subcommand("check", "Parse a cal file and report its records or the first error");
  check->add_option("cal", check_path, "Cal file")->required();

  fgmcal::SpinModelRequest sm;
  auto* spin_model = add_spin_model_command(app, sm);

  L2Args l2;
  auto* l2_cmd = add_l2_command(app, l2);

  FGMCAL_CLI_PARSE(app, argc, argv);
  if (l2_cmd->parsed()) return run_l2(l2, argv[0]);
  if (spin_model->parsed()) return run_spin_model(sm);
  if (build->parsed()) return run_build(b);
  if (apply->parsed()) return run_apply(a);
  if (check->parsed()) return run_check(check_path);
  return 2;
}
