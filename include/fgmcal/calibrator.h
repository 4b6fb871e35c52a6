// Calibrator: applies a CalFile to batches of raw counts.
//
// Folds kr, Mcal, Ocal and Mfilter into one cached Affine3 per (cal file
// version, record, rate, filter state, range, spin period) and runs the SIMD
// kernel over runs of samples that share a record; a batch is split at every
// record change so each sample gets the record in force at its own time.
// Probe-E Bz drift (16-token records) is added to z after the kernel. The
// options of the spedas profile (cal_math.h) act here too: FGE calibrated
// whatever its mode, and probe E's Bz NaN from kProbeEBzUnusableFrom.
//
// Thread-safety: a Calibrator holds a mutable cache; use one per thread.
// Allocation: none after construction.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "fgmcal/cal_file.h"
#include "fgmcal/cal_math.h"
#include "fgmcal/sample_views.h"

namespace fgmcal {

// Sample i is at times[i] when given, else at start + i / rate (the wire
// contract's definition; division, not multiplication by a rounded period).
struct TimeAxis {
  double start = 0.0;
  double rate = 1.0;
  std::span<const double> times{};
  double at(size_t i) const { return times.empty() ? start + static_cast<double>(i) / rate : times[i]; }
};

// Bits of ApplyReport::flags (and SslFrame.flags on the wire).
enum ApplyFlag : uint32_t {
  kFlagNonStandardMode = 1u << 0,        // mode != 0: samples are NaN
  kFlagFilterCorrected = 1u << 1,        // Mfilter applied
  kFlagBeforeFirstRecord = 1u << 2,      // some sample precedes the first record
  kFlagRecordChange = 1u << 3,           // the batch spans more than one record
  kFlagBzDrift = 1u << 4,                // a probe-E Bz drift term was applied
  kFlagDacCorrected = 1u << 5,           // a DAC non-linearity correction was added to the counts
  kFlagBzUnavailable = 1u << 6,          // probe E from 2024-05-25 (spedas profile): Bz is NaN, sensor unusable
  kFlagSpinTone = 1u << 7,               // the mission's spin-tone offset was subtracted from x, y (offline, exact)
  kFlagSpinToneEstimated = 1u << 8,      // a live estimate of the spin-tone offset was subtracted from x, y
  kFlagMissingCount = 1u << 9,           // CSV input: a count was empty or NaN, the row is NaN
  kFlagSpinHarmonics = 1u << 10,         // the mission's spin-harmonic offsets were subtracted (spin_harmonics.h)
  kFlagSpinHarmonicsSkipped = 1u << 11,  // spin harmonics on but not removed: no phase reference, or (frames:
                                         // fgmcald, apply on recordings) no table for the month (CSV: an error)
};

struct ApplyReport {
  size_t first_record = 0;  // record used for sample 0
  size_t records_used = 0;  // distinct record runs in the batch
  size_t nan_samples = 0;
  size_t bz_unavailable = 0;  // samples whose Bz is NaN by the probe-E rule
  uint32_t flags = 0;
};

class Calibrator {
 public:
  explicit Calibrator(CalOptions opts = {});

  const CalOptions& options() const { return opts_; }

  // Calibrates in.size() samples with the acquisition state `p` at times
  // `t` into `out`. `cal_version` identifies the CalFile's content for the
  // cache (change it whenever `cal` is replaced).
  // `records`, when not empty, gets each sample's record index (the one its
  // Mcal and Ocal came from, NaN samples of a non-standard mode included), so
  // a caller's per-sample flags and cal_time need no second CalFile::select.
  // REQUIRES: !cal.empty(); out.size() >= in.size(); p.rate_hz > 0, finite;
  // records.empty() || records.size() >= in.size().
  ApplyReport apply(const CalFile& cal, uint64_t cal_version, const SampleParams& p, const TimeAxis& t,
                    const CountsView& in, const SslView& out, std::span<uint32_t> records = {});

  // The scalar oracle: per sample, record selection, fold and a plain loop.
  static ApplyReport apply_reference(const CalFile& cal, const CalOptions& opts, const SampleParams& p,
                                     const TimeAxis& t, const CountsView& in, const SslView& out);

  uint64_t cache_hits() const { return hits_; }
  uint64_t cache_misses() const { return misses_; }

 private:
  struct Entry {
    bool valid = false;
    uint64_t version = 0;
    size_t record = 0;
    double rate = 0.0, spin = 0.0;
    uint8_t range[3] = {0, 0, 0};
    DataType type = DataType::kFgl;
    uint8_t filter = 0;
    Affine3 affine{};
  };
  const Affine3& lookup(const CalFile& cal, uint64_t version, size_t record, const SampleParams& p);

  CalOptions opts_;
  static constexpr size_t kCacheSize = 16;
  std::array<Entry, kCacheSize> cache_{};
  size_t next_slot_ = 0;
  uint64_t hits_ = 0, misses_ = 0;
};

}  // namespace fgmcal
