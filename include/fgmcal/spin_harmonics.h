// Spin-harmonic removal: the last step of the mission's default calibration
// (MISSION_PROCESSING.md section 6; SPEDAS thm_cal_fgm_spin_harmonics.pro
// called by thm_cal_fgm.pro). Spin-phase-dependent offsets S(phi) read from
// monthly tables are subtracted from the sensor-axis values kr (raw + dac)
// before the cal matrix:
//   B_ssl = Mfilt (Mcal (kr (raw + dac) - S(phi)) - Ocal),
// which, Mcal and Mfilt being linear, is the kernel's output minus
// Mfilt Mcal S(phi): the form applied here (apply_spin_harmonics).
// Thread-safety: a SpinHarmonicTable is immutable; a SpinHarmonicSource is
// used by one thread (it loads tables lazily).
#pragma once

#include <array>
#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "fgmcal/cal_file.h"
#include "fgmcal/cal_math.h"
#include "fgmcal/status.h"

namespace fgmcal {

// One table: rows (DEGREE, XOFFSET, YOFFSET, ZOFFSET) as the mission reads
// them (read_ascii with spin_harmonic_template.dat): no header; fields
// separated by runs of blanks or tabs; blank lines skipped; extra tokens
// ignored; a missing or unreadable field is NaN. DEGREE must increase (the
// interpolation needs it; the mission's tables do).
class SpinHarmonicTable {
 public:
  struct Row {
    double degree;
    std::array<double, 3> offset;  // nT, sensor axes 1..3
  };
  static Result<SpinHarmonicTable> parse(std::string_view text, const std::string& source);
  static Result<SpinHarmonicTable> load(const std::string& path);
  // S(phi) for phi in degrees: linear in DEGREE (IDL INTERPOL), no
  // wrap-around at 360: below the first or above the last row it is
  // extrapolated from the first two or the last two rows.
  std::array<double, 3> at(double phi_deg) const;
  size_t size() const { return rows_.size(); }
  const std::string& source() const { return source_; }

 private:
  std::vector<Row> rows_;
  std::string source_;
};

// The mission's monthly file name: th<p>_<YYYYMM>01_<YYYYMM><last day>_avgdist.txt.
std::string spin_harmonic_month_file(size_t probe, int year, int month);
// th<p>_default_avgdist.txt
std::string spin_harmonic_default_file(size_t probe);

// Where the tables come from: one file for every probe and month, or a
// directory of the mission's monthly files and default files (in the
// directory itself or below it in th?/l1/fgm/0000/spin_cal/, the mission's
// layout). A month's table is its monthly file, else the probe's default.
class SpinHarmonicSource {
 public:
  // REQUIRES: path names an existing file or directory.
  explicit SpinHarmonicSource(std::string path);
  // The table of `probe` for the UTC month of t, or an error naming the month
  // and the files looked for (no monthly file and no default), or the bad
  // table's file:line. Loads each file once and remembers each month's
  // answer, a table or the miss: a month without a table costs a lookup a
  // sample after its first, nothing allocated (the miss's Status is shared).
  Result<const SpinHarmonicTable*> table_for(size_t probe, double t);
  // Loads every table of the path now (each probe's monthly and default
  // files): table_for does no I/O afterwards (the daemon's worker). Returns
  // the first bad table's file:line.
  Status preload();
  const std::string& path() const { return path_; }

 private:
  // A month's answer: its table, or null and why (the files looked for).
  struct Month {
    const SpinHarmonicTable* table = nullptr;
    Status missing;
  };
  Result<const SpinHarmonicTable*> load_once(const std::string& file);
  // Looks for the month's file, then the default; an error only for a bad table.
  Result<Month> find_month(size_t probe, int year, int month);
  static Result<const SpinHarmonicTable*> answer(const Month& m);
  std::string path_;
  bool is_dir_ = false;
  std::shared_ptr<const SpinHarmonicTable> single_;
  std::map<std::string, std::shared_ptr<const SpinHarmonicTable>> files_;  // by path; null: not there
  std::map<std::pair<size_t, int>, Month> months_;                         // (probe, year*12+month-1)
  bool preloaded_ = false;
  // The month of the last answer (in months_, whose nodes stay put): [last_lo_, last_hi_) unix s.
  size_t last_probe_ = 0;
  double last_lo_ = 0.0, last_hi_ = 0.0;
  const Month* last_ = nullptr;
};

// Shadow intervals (start <= t < stop, unix s) in which the step is not
// applied: CSV `start,stop`, a header line allowed, sorted on load.
class ShadowIntervals {
 public:
  ShadowIntervals() = default;  // none
  static Result<ShadowIntervals> load(const std::string& path);
  // The spin model's eclipses (SpinModel::shadows), [start, end] in time order.
  static ShadowIntervals from_spans(std::vector<std::pair<double, double>> spans) {
    ShadowIntervals s;
    s.spans_ = std::move(spans);
    return s;
  }
  bool contains(double t) const;

 private:
  std::vector<std::pair<double, double>> spans_;
};

// Mfilt Mcal of a record and acquisition state: what S(phi) is multiplied by.
// One per run of samples that share them (the callers cache it: a sample's
// cost is then the table lookup and this product).
struct HarmonicMatrix {
  double m[9];
};
HarmonicMatrix harmonic_matrix(const CalRecord& rec, const SampleParams& p, const CalOptions& opts);

// Subtracts m S from b (SSL nT as the kernel gave it).
inline void apply_spin_harmonics(const HarmonicMatrix& m, const std::array<double, 3>& s, double* bx, double* by,
                                 double* bz) {
  *bx -= m.m[0] * s[0] + m.m[1] * s[1] + m.m[2] * s[2];
  *by -= m.m[3] * s[0] + m.m[4] * s[1] + m.m[5] * s[2];
  *bz -= m.m[6] * s[0] + m.m[7] * s[1] + m.m[8] * s[2];
}

}  // namespace fgmcal
