// Calibration math of THM_SOC_113 section 2.2/3: kr, Mfilter and the fold
//   Bssl = Mfilter (Mcal kr Bfs - Ocal)   ->   Bssl = A Bfs - o
// with A = Mfilter Mcal diag(kr) and o = Mfilter Ocal, one Affine3 per
// (cal record, rate, filter state, range).
// Thread-safety: pure functions.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string_view>

#include "fgmcal/cal_file.h"
#include "fgmcal/fgm_header.h"
#include "fgmcal/names.h"

namespace fgmcal {

enum class FilterModel : uint8_t {
  // The document's amplitude 1/d and delay rotation, with the rotation sense of
  // the document authors' implementation (thm_cal_fgm.pro before 2007-05-21:
  // delaym[0,1] = -sin a, delaym[1,0] = sin a in IDL's [column,row] order),
  // i.e. R = [[cos a, sin a],[-sin a, cos a]], a = -pi f_spin / f_s.
  kSeed,
  // Same amplitude, rotation as printed in CALIBRATION.md:
  // R = [[cos a, -sin a],[sin a, cos a]]. Offered because the two sources differ.
  kSeedCalmd,
  // The flight-data processing: amplitude only, normalised to the 128 Hz stage.
  kSpedas,
  // No filter correction.
  kNone,
};
inline constexpr NameTable<FilterModel, 4> kFilterModelNames{{{{FilterModel::kSeed, "seed"},
                                                               {FilterModel::kSeedCalmd, "seed-calmd"},
                                                               {FilterModel::kSpedas, "spedas"},
                                                               {FilterModel::kNone, "none"}}}};
inline std::optional<FilterModel> parse_filter_model(std::string_view s) {
  return kFilterModelNames.parse(s);
}
inline const char* filter_model_name(FilterModel m) {
  return kFilterModelNames.name(m);
}

enum class KrMode : uint8_t {
  kHeader,  // kr = 50000 / 2^(16+range) per axis (the document)
  kFixed,   // kr = 25000 / 2^23 for every sample (the flight-data processing)
};
inline constexpr NameTable<KrMode, 2> kKrModeNames{{{{KrMode::kHeader, "header"}, {KrMode::kFixed, "fixed"}}}};
inline std::optional<KrMode> parse_kr_mode(std::string_view s) {
  return kKrModeNames.parse(s);
}

// A named set of processing choices (README "Mission processing").
enum class Profile : uint8_t {
  kSeed,    // the design document's own choices (the default)
  kSpedas,  // the mission's default processing (SPEDAS thm_cal_fgm.pro)
};
inline constexpr NameTable<Profile, 2> kProfileNames{{{{Profile::kSeed, "seed"}, {Profile::kSpedas, "spedas"}}}};
inline std::optional<Profile> parse_profile(std::string_view s) {
  return kProfileNames.parse(s);
}
inline const char* profile_name(Profile p) {
  return kProfileNames.name(p);
}

// How the spin tone (spin_tone.h) is handled: not at all, the mission's batch
// algorithm (offline only: it needs minutes of the future), or the causal
// estimate (the daemon; offline too, to reproduce it).
enum class SpinToneMode : uint8_t { kOff, kExact, kLive };
// "on" is the exact removal (offline); the daemon's switch is on/off (kSwitchNames), on = live.
inline constexpr NameTable<SpinToneMode, 3> kSpinToneModeNames{
    {{{SpinToneMode::kExact, "on"}, {SpinToneMode::kLive, "live"}, {SpinToneMode::kOff, "off"}}}};
inline std::optional<SpinToneMode> parse_spin_tone_mode(std::string_view s) {
  return kSpinToneModeNames.parse(s);
}
inline const char* spin_tone_mode_name(SpinToneMode m) {
  return kSpinToneModeNames.name(m);
}

// A spin period a THEMIS probe can have (it spins in about 3 s). Anything
// outside is a corrupted field, refused where it enters (cal file, frame,
// CSV row): a finite 1e-308 s made the filter factor infinite.
inline constexpr double kMinSpinPeriod = 0.5, kMaxSpinPeriod = 60.0;
inline bool valid_spin_period(double s) {
  return s >= kMinSpinPeriod && s <= kMaxSpinPeriod;
}

// Probe E's Bz sensor is not usable from this time on (2024-05-25T00:00:00Z,
// thm_cal_fgm.pro); under the spedas profile its Bz is NaN with kFlagBzUnavailable.
inline constexpr double kProbeEBzUnusableFrom = 1716595200.0;

struct CalOptions {
  FilterModel filter_model = FilterModel::kSeed;
  KrMode kr_mode = KrMode::kHeader;
  // Header filter mode whose data were averaged on board (SPEDAS: 2).
  unsigned averaging_mode = 2;
  // The profile these options came from (recorded in the output).
  Profile profile = Profile::kSeed;
  // Mfilter only below 128 Hz (the document). The mission applies dfilt at
  // every rate when the header filter mode says averaged (exactly 1 at 128 Hz).
  bool filter_below_128_only = true;
  // FGE has no mode bits in the mission's processing: calibrated whatever the
  // mode field says.
  bool fge_ignores_mode = false;
  // Probe E from kProbeEBzUnusableFrom: Bz NaN, flagged.
  bool probe_e_bz_unusable = false;
  // Cal-file tokens 14-15 (Bz drift) read for probe E only.
  bool bz_drift_probe_e_only = false;
  // The DAC non-linearity correction on the raw counts (dac_correction.h).
  bool dac_correction = false;
  // Spin-tone removal of SSL x and y after calibration. The spedas profile
  // sets kExact; the daemon, which cannot wait for the future, runs kLive.
  SpinToneMode spin_tone = SpinToneMode::kOff;
};

// Every option a profile sets; single options may be overridden afterwards.
CalOptions options_for_profile(Profile p);

// Per-sample (or per-frame) acquisition state, from the header or the input.
struct SampleParams {
  DataType type = DataType::kFgl;
  double rate_hz = 0.0;  // REQUIRES: > 0 and finite
  uint8_t range[3] = {8, 8, 8};
  uint8_t mode = 0;          // != 0: non-standard, output NaN
  uint8_t filter = 0;        // header filter mode
  double spin_period = 0.0;  // > 0 overrides the cal record's
};

// Returns true iff a and b are one acquisition state: the kernel treats
// their samples alike (one run of rows; one spin-harmonic matrix per record).
inline bool same_state(const SampleParams& a, const SampleParams& b) {
  return a.type == b.type && a.rate_hz == b.rate_hz && a.range[0] == b.range[0] && a.range[1] == b.range[1] &&
         a.range[2] == b.range[2] && a.mode == b.mode && a.filter == b.filter && a.spin_period == b.spin_period;
}

constexpr double kFixedKr = 25000.0 / 8388608.0;  // 25000 / 2^23

// kr = 50000 / 2^(16+range) nT per count.
double kr_for_range(unsigned range);

// The document's 1/d, d = sin(pi f_spin/f_s) / (pi f_spin/f_s).
double seed_amplitude_factor(double rate_hz, double spin_period);
// SPEDAS dfilt = (128/f_s) sin(pi/(128 T)) / sin(pi/(f_s T)).
double spedas_amplitude_factor(double rate_hz, double spin_period);

// Returns true iff Mfilter is applied: model != none, mode standard, filter
// mode == averaging mode, the data type is not FGE and (when
// opts.filter_below_128_only) f_s < 128 Hz.
bool filter_applies(const CalOptions& opts, const SampleParams& p);

// Mfilter of `model` (identity for kNone).
Eigen::Matrix3d filter_matrix(FilterModel model, double rate_hz, double spin_period);

// out = m * counts - o, m row-major. 64-byte aligned so the kernel's
// broadcasts come from one cache line.
struct alignas(64) Affine3 {
  double m[9];
  double o[3];
};

// Folds record, kr and Mfilter. spin period: p.spin_period if > 0, else the
// record's.
Affine3 fold(const CalRecord& rec, const SampleParams& p, const CalOptions& opts);

}  // namespace fgmcal
