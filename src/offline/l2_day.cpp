#include "fgmcal/l2_day.h"

#include <filesystem>

#include "fgmcal/attitude_file.h"
#include "fgmcal/cdf.h"
#include "fgmcal/l1_fgm.h"
#include "fgmcal/l2_cdf.h"
#include "fgmcal/spin_fit_cdf.h"
#include "fgmcal/state_cdf.h"

namespace fgmcal {
namespace {

std::string leaf(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

}  // namespace

std::string l1_day_of_name(const std::string& path) {
  const std::string base = leaf(path);
  // th?_l1_fgm_YYYYMMDD...: the date after the 11-character prefix.
  if (base.size() < 19 || base.compare(3, 8, "_l1_fgm_") != 0) return {};
  const std::string d = base.substr(11, 8);
  for (char c : d)
    if (c < '0' || c > '9') return {};
  return d;
}

Result<std::string> write_l2_day(const L2DayArgs& a) {
  const std::string probe = probe_from_l1_name(a.l1), day = l1_day_of_name(a.l1);
  if (probe.empty() || day.empty())
    return Status::invalid_argument(a.l1 +
                                    ": not named th?_l1_fgm_YYYYMMDD_v01.cdf (the probe and day of its L2 file)");
  const std::string out = l2_day_path(a.out_tree, probe, day);
  ApplyRun run;
  run.opts = a.opts;
  run.cal = a.cal;
  run.harmonics = a.harmonics;
  run.in = a.l1;
  run.generated_by = a.generated_by;
  run.probe = probe;
  run.quiet = a.quiet;
  // The mission's products: every coordinate system, the spin model, the spin axis of the day's state file.
  if (Status st = attach_spin_model(a.state, a.model_opts, nullptr, &run); !st.is_ok()) return st;
  // The spin axis of the day's own state file (its name has the day), else the first one.
  std::string att_file = a.attitude;
  for (const std::string& s : a.state)
    if (att_file.empty() && leaf(s).find("_l1_state_" + day) != std::string::npos) att_file = s;
  auto att = load_attitude_file(att_file.empty() ? a.state.front() : att_file);
  if (!att.is_ok()) return att.status();
  run.products.dsl = run.products.gse = run.products.gsm = true;
  run.products.attitude = std::make_shared<const Attitude>(std::move(att.value()));
  run.products.probe = probe;
  run.products.source = a.l1;
  run.products.generated_by = a.generated_by;
  auto file = cdf::CdfFile::open(a.l1);
  if (!file.is_ok()) return file.status();
  auto series = read_l1_fgm(file.value(), probe, std::nullopt);
  if (!series.is_ok()) return series.status();
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(out).parent_path(), ec);
  if (ec) return Status::io_error(out + ": cannot create its directory: " + ec.message());
  // ISTP's syntax for a CDF parent: "CDF>" and its logical file id (its stem).
  const auto parent = [](const std::string& p) { return "CDF>" + std::filesystem::path(p).stem().string(); };
  std::vector<std::string> parents{parent(a.l1)};
  for (const std::string& s : a.state) parents.push_back(parent(s));
  CalibratedCsvColumns cols{.frame = false, .spin_tone = a.opts.spin_tone != SpinToneMode::kOff};
  cols.dsl = cols.gse = cols.gsm = true;
  auto l2 = L2CdfWriter::create(out, {probe, cols, 0, a.l1, a.generated_by, parents});
  if (!l2.is_ok()) return l2.status();
  auto fits = SpinFitCdfWriter::attach(l2.value()->file(), probe, true, true);
  if (!fits.is_ok()) return fits.status();
  run.shared_cdf = l2.value().get();
  for (const L1Series& s : series.value()) {
    ApplyRun one = run;
    one.l1_input = true;
    // The spin fits of FGL, the continuous type, are the file's thP_fgs_*.
    one.products.shared_fits = s.type == DataType::kFgl ? fits.value().get() : nullptr;
    CsvInput in;
    const std::string name = a.l1 + ": " + probe + "_" + data_type_name(s.type);
    if (Status st =
            open_rows_input(&s.rows, name, a.opts, *a.cal, a.dac_table ? *a.dac_table : DacTable::builtin(), &in);
        !st.is_ok())
      return st;
    if (Status st = apply_rows(one, in, out); !st.is_ok()) return st;
  }
  if (Status st = fits.value()->close(); !st.is_ok()) return st;
  if (Status st = l2.value()->close(); !st.is_ok()) return st;
  return out;
}

}  // namespace fgmcal
