#include "fgmcal/apply_run.h"

#include "fgmcal/apply_output.h"
#include "fgmcal/apply_report.h"
#include "fgmcal/cdf.h"
#include "fgmcal/l1_fgm.h"
#include "fgmcal/spin_model_table.h"
#include "fgmcal/state_cdf.h"

namespace fgmcal {
namespace {

// `<stem>_<suffix><ext>`: out.csv -> out_fgl.csv.
std::string with_suffix(const std::string& path, const std::string& suffix) {
  const size_t slash = path.find_last_of('/'), dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return path + "_" + suffix;
  return path.substr(0, dot) + "_" + suffix + path.substr(dot);
}

}  // namespace

Status open_spin_harmonics(const std::string& tables, const std::string& shadows, const CalFile& cal,
                           const std::string& cal_path, SpinHarmonicInput* h) {
  if (cal.probe() < 0)
    return Status::invalid_argument(cal_path +
                                    ": the spin-harmonic tables are per probe: name the cal file th?_fgmcal.txt or "
                                    "pass --probe");
  h->source = std::make_unique<SpinHarmonicSource>(tables);
  if (!shadows.empty()) {
    auto s = load_shadow_intervals(shadows);
    if (!s.is_ok()) return s.status();
    h->shadows = std::make_unique<ShadowIntervals>(std::move(s.value()));
  }
  h->step = {h->source.get(), h->shadows.get(), static_cast<size_t>(cal.probe())};
  return Status::ok();
}

Status attach_spin_model(const std::vector<std::string>& state, const SpinModelOptions& opts,
                         SpinHarmonicInput* harmonics, ApplyRun* run) {
  const std::vector<std::string> files = split_list_values(state);
  if (files.empty()) return Status::ok();
  auto m = load_spin_model(files, opts, run->probe.size() == 3 ? run->probe[2] : '\0');
  if (!m.is_ok()) return m.status();
  run->spin_model = std::make_shared<const SpinModel>(std::move(m.value()));
  for (const std::string& f : files) run->state_files += (run->state_files.empty() ? "" : ",") + f;
  // The model's eclipses are the shadows of spin-harmonic removal unless --shadows named others.
  if (harmonics && !harmonics->shadows) {
    harmonics->shadows = std::make_unique<ShadowIntervals>(ShadowIntervals::from_spans(run->spin_model->shadows()));
    harmonics->step.shadows = harmonics->shadows.get();
  }
  return Status::ok();
}

Status apply_rows(const ApplyRun& r, CsvInput& in, const std::string& out_path) {
  OfflineProducts prod(r.products);
  const bool cdf_out = r.shared_cdf || (out_path != "-" && is_cdf_path(out_path));
  OfflineProducts* pp = r.products.any() || cdf_out ? &prod : nullptr;
  const ApplyOutputArgs oa{out_path, r.probe,
                           prod.columns({.frame = false, .spin_tone = r.opts.spin_tone != SpinToneMode::kOff}), r.in,
                           r.generated_by, r.shared_cdf};
  auto out = ApplyOutput::open(oa);
  if (!out.is_ok()) return out.status();
  out.value()->attach(prod);
  CsvApplyStats stats;
  // The exact spin-tone removal needs each series whole: the rows are kept,
  // the mission's algorithm runs over each series, then they are written.
  SpinTonePlan tone;
  std::FILE* csv = out.value()->csv();
  const CsvApplySteps steps{in.dac.get(), &tone, pp, r.harmonics, r.spin_model.get(), r.progress};
  Status st = calibrate_csv(*r.cal, r.opts, *in.reader, csv, steps, &stats);
  if (st.is_ok() && r.opts.spin_tone == SpinToneMode::kExact) {
    tone.solve(*r.cal);
    st = tone.write(csv, &stats, pp);
  }
  if (st.is_ok()) st = prod.finish();
  if (!st.is_ok()) prod.abandon();
  if (r.progress) std::fputc('\n', stderr);
  const bool to_stdout = out.value()->to_stdout();
  st = out.value()->finish(st);
  if (!st.is_ok()) {
    const std::string tail = to_stdout ? "; output on stdout is incomplete (" + std::to_string(stats.samples) +
                                             " samples written before the error)"
                                       : "; no output written to " + out_path;
    return Status(st.code() == Status::Code::kIoError ? Status::io_error(st.message() + tail)
                                                      : Status::invalid_argument(st.message() + tail));
  }
  if (r.quiet) return Status::ok();
  print_summary(r.opts, stats);
  print_phase_source(r.state_files, r.l1_input, stats);
  print_harmonics(r.spin_harmonics, stats);
  print_products(r.products, prod.stats());
  return Status::ok();
}

Status apply_l1(const ApplyRun& r, const DacTable& dac_table, std::optional<DataType> only, const std::string& out) {
  auto file = cdf::CdfFile::open(r.in);
  if (!file.is_ok()) return Status::parse_error(file.status().message() + "; no output written to " + out);
  auto series = read_l1_fgm(file.value(), r.probe, only);
  if (!series.is_ok()) return Status::parse_error(series.status().message() + "; no output written to " + out);
  for (const L1Series& s : series.value()) {
    const std::string type = data_type_name(s.type);
    const std::string path = only ? out : with_suffix(out, type);
    ApplyRun one = r;
    one.l1_input = true;
    if (!only && !one.products.spin_fits_path.empty())
      one.products.spin_fits_path = with_suffix(one.products.spin_fits_path, type);
    CsvInput in;
    const std::string name = r.in + ": " + r.probe + "_" + type;
    if (Status st = open_rows_input(&s.rows, name, r.opts, *r.cal, dac_table, &in); !st.is_ok()) return st;
    if (Status st = apply_rows(one, in, path); !st.is_ok()) return st;
  }
  return Status::ok();
}

}  // namespace fgmcal
