// calibrate_csv: the offline pipeline of `fgmcal apply` (CSV in, CSV out).
//
// Streams in fixed batches (constant memory), groups consecutive samples with
// equal acquisition state into kernel runs, and writes
//   time,bx,by,bz,flags,cal_time[,spin_tone_x,spin_tone_y][,bx_dsl,...][,bx_gse,...][,bx_gsm,...]
// with every number in shortest round-trip form and NaN as "nan".
// Thread-safety: none needed; one call per thread.
#pragma once

#include <array>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "fgmcal/cal_file.h"
#include "fgmcal/calibrated_csv.h"
#include "fgmcal/calibrator.h"
#include "fgmcal/csv_samples.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/phase_reference.h"
#include "fgmcal/spin_harmonics.h"
#include "fgmcal/spin_tone.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct CsvApplyStats {
  uint64_t samples = 0;
  uint64_t nan_samples = 0;
  uint64_t filter_corrected = 0;
  uint64_t dac_corrected = 0;        // samples with a non-zero DAC correction on some component
  uint64_t dac_jumps = 0;            // jumps corrected (correction becoming non-zero), all components
  uint64_t bz_unavailable = 0;       // probe-E Bz set to NaN (spedas profile)
  uint64_t time_backwards = 0;       // rows earlier than the previous row of their data type (warned, calibrated)
  uint64_t spin_tone_corrected = 0;  // rows whose x, y had a spin-tone offset removed
  uint64_t missing_counts = 0;       // rows with an empty or NaN count (output NaN, kFlagMissingCount)
  uint64_t harmonics_corrected = 0;  // rows whose spin harmonics were removed (kFlagSpinHarmonics)
  uint64_t harmonics_no_phase = 0;   // rows left uncorrected for want of a phase reference
  uint64_t harmonics_shadow = 0;     // rows left uncorrected in shadow
  uint64_t beyond_spin_model = 0;    // rows more than 1 h outside the spin model (extrapolated)
};

// The spin-harmonic step of calibrate_csv (spin_harmonics.h): its tables, the
// shadows (may be null) and the probe whose tables apply.
struct SpinHarmonicStep {
  SpinHarmonicTables* source = nullptr;
  const ShadowIntervals* shadows = nullptr;
  size_t probe = 0;
};

struct CollectedSeries;  // collected_series.h, offline's own
class OfflineProducts;   // offline_products.h

// The offline spin-tone removal (spin_tone.h) needs each data type's whole
// calibrated series: calibrate_csv on an unsolved plan keeps every row here
// instead of writing it (~80 bytes a sample with the offsets), solve() runs the mission's
// algorithm over each series, write() prints the rows in input order with the
// offsets subtracted and in columns spin_tone_x, spin_tone_y.
class SpinTonePlan {
 public:
  SpinTonePlan();
  ~SpinTonePlan();
  SpinTonePlan(SpinTonePlan&&) noexcept;
  void collect(DataType type, double t, double x, double y, double z, uint32_t flags, double cal_time,
               const PhaseReference& phase);
  void solve(const CalFile& cal);
  bool solved() const { return solved_; }
  // REQUIRES: solved(). Adds the corrected rows to stats->spin_tone_corrected;
  // `products` (may be null) adds its columns and takes each row in order.
  Status write(std::FILE* out, CsvApplyStats* stats, OfflineProducts* products);

 private:
  Status format_slice(size_t r0, size_t r1, std::array<size_t, 3> pos, CalibratedCsvColumns cols,
                      OfflineProducts* products, char* text, size_t* bytes) const;
  std::array<std::unique_ptr<CollectedSeries>, 3> series_;
  std::vector<uint8_t> order_;  // the data type of each input row
  bool solved_ = false;
};

// The offline DAC correction, exactly as the mission runs it over a whole
// series, in one pass over the input. DacSeries gives a sample's final
// correction when the next sample of its series arrives (the mission's last
// sample of a series gets 0), so the rows read wait in the caller's buffer
// until their series has moved on: feed() returns how many leading rows are
// final. Rows of one type interleaved with another wait for the other's next
// sample (a few rows); where a series pauses for long (a burst of FGH ends
// while FGL goes on), the caller calls settle() once it holds more than it
// wants, which reads ahead in the input for that series' next sample instead
// of holding every row until then. The step costs DacSeries::run
// over each run of rows of one type (its vectorised steady path far from
// the thresholds) and nothing else.
struct DacCorrection {
  int32_t s[3] = {0, 0, 0};
  int32_t& operator[](size_t c) { return s[c]; }
  int32_t operator[](size_t c) const { return s[c]; }
};

class DacStream {
 public:
  // REQUIRES: probe < kNumProbes.
  DacStream(const DacTable& table, size_t probe);
  // Takes rows[from..] (the rows read since the last call, after the ones
  // held) into the series and sets their corrections in `corr` (same
  // indices) as they become final. Returns the number of leading rows of
  // `rows` whose corrections are all final.
  // REQUIRES: corr.size() >= rows.size(); rows[0, from) are the rows fed
  // before and not dropped, unchanged.
  size_t feed(std::span<const CsvSample> rows, size_t from, std::span<DacCorrection> corr);
  // Decides the earliest undecided row by reading ahead in `in` (not
  // consuming) for its series' next sample. Returns the reader's error.
  Status settle(std::span<const CsvSample> rows, std::span<DacCorrection> corr, CsvSampleReader& in);
  // End of input: every row still undecided is the last of its series (0).
  void finish();
  // The caller removed its first k rows (all final).
  void drop(size_t k);
  // Leading rows final among `held` rows.
  size_t ready(size_t held) const;
  uint64_t jumps() const;
  uint64_t settled() const { return settled_; }

 private:
  // rows[begin, end): one data type, none missing.
  void take_run(std::span<const CsvSample> rows, size_t begin, size_t end, std::span<DacCorrection> corr);

  std::array<std::array<DacSeries, 3>, 3> series_{};  // [data type][component]
  std::array<size_t, 3> pending_{};  // per data type: the row whose correction waits for the next sample
  uint64_t settled_ = 0;
  std::vector<int32_t> work_;  // a run's counts of one component
};

// Called after every batch with the running stats (for a progress display).
using ProgressFn = std::function<void(const CsvApplyStats&, uint64_t bytes_read)>;

class SpinModel;  // spin_model.h (products)

// The optional steps of calibrate_csv; a null member is a step that is off.
struct CsvApplySteps {
  // The DAC correction when opts.dac_correction.
  DacStream* dac = nullptr;
  // When opts.spin_tone == kExact, an unsolved plan: the rows are kept in it
  // and nothing is written (`out` may be null; SpinTonePlan::write prints
  // them). With kLive each data type's rows go through a SpinToneLive in
  // order and end in spin_tone_x,spin_tone_y (what was subtracted).
  SpinTonePlan* spin = nullptr;
  // The coordinate columns and spin fits (offline_products.h).
  OfflineProducts* products = nullptr;
  // The spin-harmonic removal, after kr and the DAC correction and before the
  // spin tone; a month without a table is an error.
  const SpinHarmonicStep* harmonics = nullptr;
  // The mission's spin model: every row's phase reference and spin period
  // (the rows' own sun_pulse_time and spin_period are then not used).
  const SpinModel* spin_model = nullptr;
  ProgressFn progress;
};

// Returns the first input error (naming file and line) or an I/O error; the
// caller decides what happens to the partial output.
// Output flags per row: the ApplyFlag bits of that sample.
Status calibrate_csv(const CalFile& cal, const CalOptions& opts, CsvSampleReader& in, std::FILE* out,
                     const CsvApplySteps& steps, CsvApplyStats* stats);

}  // namespace fgmcal
