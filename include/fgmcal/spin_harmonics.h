// Spin-harmonic removal: the last step of the mission's default calibration
// (MISSION_PROCESSING.md section 6; SPEDAS thm_cal_fgm_spin_harmonics.pro
// called by thm_cal_fgm.pro). Spin-phase-dependent offsets S(phi) read from
// monthly tables are subtracted from the sensor-axis values kr (raw + dac)
// before the cal matrix:
//   B_ssl = Mfilt (Mcal (kr (raw + dac) - S(phi)) - Ocal),
// which, Mcal and Mfilt being linear, is the kernel's output minus
// Mfilt Mcal S(phi): the form applied here (apply_spin_harmonics).
// Pure computation: the tables' files (which month's file, where, read when)
// are io's SpinHarmonicSource (spin_harmonic_source.h), behind
// SpinHarmonicTables.
// Thread-safety: a SpinHarmonicTable is immutable; a SpinHarmonicTables is
// used by one thread (io's loads tables lazily).
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fgmcal/cal_file.h"
#include "fgmcal/cal_math.h"
#include "fgmcal/phase_reference.h"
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
  // `source` names the table in errors (source:line) and in source().
  static Result<SpinHarmonicTable> parse(std::string_view text, const std::string& source);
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

// Where each probe's table for a time comes from: io's SpinHarmonicSource
// (the mission's monthly files), or a test's. Used by one thread.
class SpinHarmonicTables {
 public:
  virtual ~SpinHarmonicTables() = default;
  // The table of `probe` for the UTC month of t, or why there is none (a
  // Status naming the month), or a bad table's error. The table stays valid
  // while this object lives.
  virtual Result<const SpinHarmonicTable*> table_for(size_t probe, double t) = 0;
};

// Shadow intervals (start <= t < stop, unix s) in which the step is not
// applied: CSV `start,stop`, a header line allowed, sorted on load (io's
// load_shadow_intervals reads the file).
class ShadowIntervals {
 public:
  ShadowIntervals() = default;  // none
  // `source` names the text in errors (source:line).
  static Result<ShadowIntervals> parse(std::string_view text, const std::string& source);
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

// The step for one sample at a time, the one both the daemon's frames
// (FrameCalibrator) and `fgmcal apply`'s rows (calibrate_csv) run: no phase,
// in a shadow, no table for the month, or the table's S(phase) taken off
// with the Mfilt Mcal of the sample's record and acquisition state (made
// once per change of either). What a caller does with a missing table is its
// own: the daemon publishes the sample uncorrected, `fgmcal apply` stops.
// Thread-safety: one remover per thread. Allocation: none per sample.
class SpinHarmonicRemover {
 public:
  enum class Outcome { kCorrected, kNoPhase, kShadow, kNoTable };
  // REQUIRES: tables, cal (and shadows when given) outlive the remover.
  SpinHarmonicRemover(SpinHarmonicTables& tables, size_t probe, const ShadowIntervals* shadows, const CalFile& cal,
                      const CalOptions& opts)
      : tables_(tables), probe_(probe), shadows_(shadows), cal_(cal), opts_(opts) {}
  // b: the kernel's SSL nT at time t, corrected in place when kCorrected.
  Outcome remove(double t, const PhaseReference& phase, const SampleParams& p, double* bx, double* by, double* bz);
  // The first missing or bad table met (kNoTable), naming the month; ok if none.
  const Status& table_error() const { return table_error_; }
  // The frame flag of an outcome: kFlagSpinHarmonics, kFlagSpinHarmonicsSkipped (no phase, no table) or 0.
  static uint32_t flag_of(Outcome o);

 private:
  SpinHarmonicTables& tables_;
  const size_t probe_;
  const ShadowIntervals* shadows_;
  const CalFile& cal_;
  const CalOptions& opts_;
  size_t rec_ = static_cast<size_t>(-1);  // the record and state of m_ (none yet)
  SampleParams params_{};
  HarmonicMatrix m_{};
  Status table_error_ = Status::ok();
};

}  // namespace fgmcal
