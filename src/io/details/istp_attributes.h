// The ISTP attributes as THEMIS uses them (CDF.md s.3; cdf_load_vars.pro
// L83-109), shared by the waveform (l2_cdf.cpp) and spin-fit
// (spin_fit_cdf.cpp) CDF writers: the global attributes, a data vector's
// attributes, and the label, time and epoch variables of a series.
#pragma once

#include <cctype>
#include <cmath>
#include <ctime>
#include <string>
#include <utility>
#include <vector>

#include "fgmcal/cdf_writer.h"
#include "fgmcal/status.h"
#include "fgmcal/tt2000.h"

namespace fgmcal::details {

inline std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

inline std::string stem(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  std::string leaf = slash == std::string::npos ? path : path.substr(slash + 1);
  if (leaf.size() > 4 && leaf.substr(leaf.size() - 4) == ".cdf") leaf.resize(leaf.size() - 4);
  return leaf;
}

// ISTP's Logical_file_id, source_descriptor_datatype_yyyyMMdd_vVV: it starts
// with Logical_source (thP_l2_fgm) whatever the file is called, the date that
// of the first record (UTC; none: the file's stem).
inline std::string logical_file_id(const std::string& probe, double first_time, const std::string& path) {
  if (!(std::fabs(first_time) < 1e11)) return stem(path);
  const std::time_t t = static_cast<std::time_t>(std::floor(first_time));
  std::tm tm{};
  gmtime_r(&t, &tm);
  char date[16];
  std::strftime(date, sizeof date, "%Y%m%d", &tm);
  return probe + "_l2_fgm_" + date + "_v01";
}

// The global attributes but Logical_file_id, which the writer adds at its
// close (logical_file_id: it needs the first record's date).
inline void global_attributes(cdf::CdfWriter& w, const std::string& probe, const std::string& source,
                              const std::string& generated_by, const std::string& path) {
  (void)path;
  const std::string p = upper(probe);
  char date[16];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::strftime(date, sizeof date, "%Y%m%d", &tm);
  const auto t = [](const std::string& s) { return std::vector<cdf::AttrValue>{cdf::CdfWriter::text(s)}; };
  w.global_attribute("Project", t("ISTP>International Solar-Terrestrial Physics"));
  w.global_attribute("Source_name", t(p + ">Themis Probe " + std::string(1, p[2])));
  w.global_attribute("Discipline", t("Space Physics>Magnetospheric Science"));
  w.global_attribute("Data_type", t("L2>Level 2"));
  w.global_attribute("Descriptor", t("FGM>Fluxgate Magnetometer"));
  w.global_attribute("Data_version", t("1"));
  w.global_attribute("Logical_source", t(probe + "_l2_fgm"));
  w.global_attribute("Logical_source_description", t("THEMIS FGM magnetic field, calibrated by fgmcal"));
  w.global_attribute("PI_name", t("U. Auster, K.H. Glassmeier"));
  w.global_attribute("PI_affiliation", t("TUBS"));
  w.global_attribute("Mission_group", t("THEMIS"));
  w.global_attribute("Instrument_type", t("Magnetic Fields (space)"));
  w.global_attribute("TEXT", t("Calibrated from " + source +
                               " by fgmcal (THM-SOC-113 and the mission's default processing). NaN where not "
                               "calibrated; FILLVAL declared, never written."));
  w.global_attribute("Generated_by", t(generated_by));
  w.global_attribute("Generation_date", t(date));
}

// The ISTP attributes of a data vector [3] in nT in coordinate system `sys`
// ("ssl", ...), timed by `<base>_epoch` (DEPEND_0) and `<base>_time`
// (DEPEND_TIME), labelled by `<base>_labl`.
inline void vector_attributes(cdf::CdfWriter& w, int v, const std::string& base, const std::string& what,
                              const std::string& sys) {
  using cdf::CdfWriter;
  w.variable_attribute("VAR_TYPE", v, CdfWriter::text("data"));
  w.variable_attribute("CATDESC", v, CdfWriter::text(what + " in " + upper(sys) + " coordinates"));
  w.variable_attribute("FIELDNAM", v, CdfWriter::text("B " + upper(sys)));
  w.variable_attribute("DISPLAY_TYPE", v, CdfWriter::text("time_series"));
  w.variable_attribute("DEPEND_0", v, CdfWriter::text(base + "_epoch"));
  w.variable_attribute("DEPEND_TIME", v, CdfWriter::text(base + "_time"));
  w.variable_attribute("LABL_PTR_1", v, CdfWriter::text(base + "_labl"));
  w.variable_attribute("UNITS", v, CdfWriter::text("nT"));
  w.variable_attribute("FILLVAL", v, CdfWriter::doubles({-1.0e31}));
  w.variable_attribute("VALIDMIN", v, CdfWriter::doubles({-1.0e5, -1.0e5, -1.0e5}));
  w.variable_attribute("VALIDMAX", v, CdfWriter::doubles({1.0e5, 1.0e5, 1.0e5}));
  w.variable_attribute("FORMAT", v, CdfWriter::text("E13.6"));
  w.variable_attribute("COORDINATE_SYSTEM", v, CdfWriter::text(upper(sys)));
}

// `<base>_labl` (bx, by, bz), `<base>_time` and `<base>_epoch` of a series.
// Returns the time and epoch variables.
inline std::pair<int, int> time_variables(cdf::CdfWriter& w, const std::string& base, const std::string& what,
                                          Status* st) {
  using cdf::CdfWriter;
  using cdf::Type;
  const int labl = w.add_variable(base + "_labl", Type::kChar, {3}, false, 2);
  w.variable_attribute("VAR_TYPE", labl, CdfWriter::text("metadata"));
  w.variable_attribute("CATDESC", labl, CdfWriter::text("Component labels of the " + what + " vectors"));
  w.variable_attribute("FIELDNAM", labl, CdfWriter::text(base + "_labl"));
  *st = w.append(labl, "bxbybz", 1);
  const int time = w.add_variable(base + "_time", Type::kDouble, {});
  w.variable_attribute("VAR_TYPE", time, CdfWriter::text("support_data"));
  w.variable_attribute("CATDESC", time, CdfWriter::text(what + " time, unix seconds UTC (bit for bit the CSV's)"));
  w.variable_attribute("FIELDNAM", time, CdfWriter::text("Time"));
  w.variable_attribute("UNITS", time, CdfWriter::text("sec"));
  w.variable_attribute("FILLVAL", time, CdfWriter::doubles({-1.0e31}));
  w.variable_attribute("FORMAT", time, CdfWriter::text("F18.6"));
  const int epoch = w.add_variable(base + "_epoch", Type::kTimeTt2000, {});
  w.variable_attribute("VAR_TYPE", epoch, CdfWriter::text("support_data"));
  w.variable_attribute("CATDESC", epoch, CdfWriter::text(what + " time, TT2000 (leap seconds to 2017-01-01)"));
  w.variable_attribute("FIELDNAM", epoch, CdfWriter::text("Epoch"));
  w.variable_attribute("UNITS", epoch, CdfWriter::text("ns"));
  w.variable_attribute("FILLVAL", epoch, CdfWriter::tt2000(cdf::kTt2000Fill));
  w.variable_attribute("VALIDMIN", epoch, CdfWriter::tt2000(cdf::tt2000_from_unix(1104537600.0)));  // 2005
  w.variable_attribute("VALIDMAX", epoch, CdfWriter::tt2000(cdf::tt2000_from_unix(4102444800.0)));  // 2100
  return {time, epoch};
}

}  // namespace fgmcal::details
