// Spin-tone removal: the third step of the mission's default processing
// (MISSION_PROCESSING.md section 3; SPEDAS thm_cal_fgm_spintone_removal.pro and
// the batch loop of thm_cal_fgm.pro). A slowly varying offset of SSL x and y
// (not z) is estimated from fits of 2.5 s chunks and subtracted.
//
// Two forms:
//  - exact (offline): the mission's algorithm over a whole series; it needs
//    the future (a running median over 5-15 min, interpolation between medians);
//  - live (SpinToneLive): a causal estimate for the daemon, the median of the
//    good chunk fits of the last block, applied to the samples after them.
// Thread-safety: pure functions; a SpinToneLive belongs to one thread.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "fgmcal/cal_file.h"
#include "fgmcal/cal_math.h"
#include "fgmcal/fgm_header.h"

namespace fgmcal {

// The per-data-type constants of thm_cal_fgm_spintone_removal.pro.
struct SpinToneConstants {
  double sample_period;  // sp, s (replaced by t[1]-t[0] for a batch of more than 2 samples)
  long chunk;            // spp, samples per fitted chunk (then trunc(2.5 / sp))
  double block_s;        // mbl: running-median block
  long min_fits;         // minodets
  double max_stddev;     // ost, nT
};
SpinToneConstants spin_tone_constants(DataType type);

inline constexpr double kSpinToneMaxResidual = 0.2;       // srt, nT: sqrt(mean square residual) of a kept fit
inline constexpr double kSpinToneMinKnotSpacing = 210.0;  // mbs: 3.5 min between the medians used
inline constexpr double kSpinToneMaxGap = 3600.0;         // mig: an interval ends at a larger gap
inline constexpr double kSpinToneChunkSeconds = 2.5;      // spp = trunc(2.5 / sp)

// The fit of y[k] = (P0 + P1 k) cos(P2 (k - P3)) + P4, k = 0..n-1, by
// Numerical Recipes' BFGS (dfpmin with lnsrch, as IDL's DFPMIN /DOUBLE),
// started where the mission starts it (half range, 0, pi/|k_max - k_min|,
// k_max, mid-range). `ok` is false when the start is not finite or the
// optimizer gave up (too many iterations, a line search going uphill): the
// mission's error handler skips such a chunk.
struct ChunkFit {
  std::array<double, 5> p{};
  double fmin = 0.0;  // mean square residual at p
  int iterations = 0;
  bool ok = false;
};
// REQUIRES: y.size() >= 2.
ChunkFit fit_chunk(std::span<const double> y);

// thm_cal_fgm_spintone_removal on one batch of one component: offset[i] is
// what the mission subtracts from data[i] (0 where it does not correct);
// corrected[i] is 1 where an offset was assigned.
// REQUIRES: time, data, offset, corrected of equal size.
void spin_tone_batch_offsets(std::span<const double> time, std::span<const double> data, DataType type,
                             std::span<double> offset, std::span<uint8_t> corrected);

// The batches of thm_cal_fgm.pro: the series is split at the cal records in
// force over it, a batch under 10 minutes is merged into the next (the last
// into the previous), durations not recomputed; batches flagged away by a
// merge are dropped (their samples get no removal). Inclusive index ranges.
struct IndexRange {
  size_t first, last;
};
std::vector<IndexRange> spin_tone_batches(std::span<const double> time, const CalFile& cal);

// The whole series of one probe and data type, exactly as the mission:
// batches, then each batch's x and y in turn, each batch seeing the result of
// the previous ones. x, y are corrected in place; off_x/off_y receive what
// was subtracted; corrected[i] is 1 where either component got an offset.
// REQUIRES: all spans of equal size.
void remove_spin_tone_exact(std::span<const double> time, std::span<double> x, std::span<double> y, DataType type,
                            const CalFile& cal, std::span<double> off_x, std::span<double> off_y,
                            std::span<uint8_t> corrected);

// The causal estimate for one probe and data type. Chunks of
// trunc(2.5 rate) samples are cut along the series (a gap over 1 h, a time
// going backwards or a rate change start a new one; a chunk whose samples
// are not contiguous is not fitted); each is fitted by linear least squares
// with the spin frequency of its frame (the model of fit_chunk with omega
// known); a fit is kept at sqrt(residual) <= 0.2 nT; a cal record change
// starts a new interval. The estimate is the
// median of the kept offsets of the last block, once there are min_fits of
// them and their stddev is within max_stddev, carried from the window's
// centre to the sample by the window's least-squares trend (a median alone
// lags a drifting offset by half a block); it applies from the sample after
// the chunk that produced it. Positions are counted in samples, so the result
// does not depend on how the series is cut into frames.
// Allocation: none after construction.
class SpinToneLive {
 public:
  SpinToneLive();
  // Processes n samples in order: subtracts the estimate in force from x, y
  // and writes it to off_x/off_y (0 where there is none). Returns the number
  // of samples corrected. `spin_period` (s) and `rate_hz` are the frame's.
  // REQUIRES: rate_hz > 0; spans of equal size.
  // `record_time` is the time of the cal record in force at start_time and
  // `next_change` the time the next one takes over (infinity if none): a new
  // record starts a new interval, as the mission's batches do (the
  // calibrated offsets jump there).
  size_t process(DataType type, double start_time, double rate_hz, double spin_period, double record_time,
                 double next_change, std::span<double> x, std::span<double> y, std::span<double> off_x,
                 std::span<double> off_y);
  // One sample at time t with its own spin period (0: the record's), in the
  // interval of the record of `cal` in force at t: what frames served by the
  // spin model and `fgmcal apply --spin-tone live`'s rows run (each sample its
  // own period and record). Returns true iff the sample was corrected.
  bool process_sample(DataType type, double t, double rate_hz, double spin_period, const CalFile& cal, double* x,
                      double* y, double* off_x, double* off_y) {
    const size_t rec = cal.select(t);
    return process(type, t, rate_hz, spin_period > 0 ? spin_period : cal[rec].spin_period, cal[rec].time,
                   cal.next_change(rec), std::span<double>(x, 1), std::span<double>(y, 1), std::span<double>(off_x, 1),
                   std::span<double>(off_y, 1)) != 0;
  }
  // A source restart: everything learnt is dropped.
  void reset();

  static constexpr size_t kMaxChunk = 2560;   // 2.5 s at 1024 Hz
  static constexpr size_t kMaxWindow = 1024;  // fits in one block (FGL: 360)

 private:
  // Chunks are numbered along the interval, so that the window (the last
  // block's worth of chunks) does not depend on the rounding of sample
  // times, which differs with how a series is cut into frames.
  struct Fit {
    int64_t chunk;
    double value;
  };
  static constexpr bool kTrend = true;
  // The kept fits of one component in the last block, in time order (a
  // ring), and the same values sorted (for the median).
  struct Window {
    std::vector<Fit> ring;
    size_t head = 0, count = 0;
    std::vector<double> sorted;
    double sum = 0.0, sumsq = 0.0, shift = 0.0;
    double sp = 0.0, spp = 0.0, spv = 0.0;  // sums of position (chunks), its square, position x value
    double half = 0.0;                      // a fit's position in its chunk: (spp - 1) / (2 spp)
    bool have_est = false;
    double est = 0.0, centre = 0.0, slope = 0.0;  // est + slope (u - centre), u in chunks
    int64_t est_chunk = 0;
    void add(int64_t chunk, double v);
    void expire(int64_t now, int64_t block_chunks);
    void update(int64_t now, int64_t block_chunks, const SpinToneConstants& k);
  };
  void end_chunk();
  bool prepare_basis(double omega);
  bool fit_live(const std::vector<double>& v, double* offset) const;

  // Chunk being filled.
  std::vector<double> cx_, cy_;
  size_t filled_ = 0;
  double chunk_t0_ = 0.0, last_t_ = 0.0, interval_t0_ = 0.0;
  bool have_interval_ = false;
  bool have_last_ = false, chunk_broken_ = false;
  double rate_ = 0.0, omega_ = 0.0, chunk_omega_ = 0.0;
  size_t spp_ = 0;
  DataType type_ = DataType::kFgl;
  // The normal equations of the current basis (omega, spp): L L^T = X^T X.
  std::vector<double> cosk_, sink_;
  double basis_omega_ = -1.0;
  size_t basis_spp_ = 0;
  double chol_[5][5]{};
  bool basis_ok_ = false;
  std::array<Window, 2> win_;  // x, y
  int64_t interval_samples_ = 0;
  double record_time_ = 0.0;  // samples since the interval began, by time (robust to rounding)
};

}  // namespace fgmcal
