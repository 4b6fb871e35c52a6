// The DAC non-linearity ("390 nT jump") correction of the mission's default
// processing (MISSION_PROCESSING.md section 2; SPEDAS thm_cal_fgm_dac_offset.pro
// and thm_fgm_find_shift_1p1c.pro with /fixed), on raw counts before kr.
//
// DacSeries is the algorithm's state for one probe, data type and sensor
// component, fed one sample at a time in series order. The mission runs over
// a whole series; a stream does not know its end, and FGL needs the next
// sample. So push() returns the *final* correction of the previous sample
// (final: equal to the whole-series result, given that another sample
// followed), and provisional() the best value for the newest one:
//   FGH, FGE: the step result (final unless the series ends there, where the
//             mission gives 0);
//   FGL:      the step evaluated with the next sample extrapolated linearly,
//             b[i+1] := 2 b[i] - b[i-1], on a copy of the state (the frame
//             rule: the next push() redoes the step with the true sample).
// Whole-series result = the finals of every sample but the last, then 0.
//
// Thread-safety: DacTable is immutable after parse; DacSeries and DacState
// belong to one thread. Allocation: none after construction.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "fgmcal/fgm_header.h"
#include "fgmcal/probe.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct DacParams {
  double threshold = 0.0;  // counts (T)
  double jump = 0.0;       // counts (J)
  double slope = 0.0;      // S
};

class DacTable {
 public:
  // Parses "probe component threshold jump slope" lines ('#' comments and
  // blank lines allowed). Returns an error naming "<name>:<line>: ..." iff a
  // line is malformed, a value is not a finite number (threshold, jump > 0,
  // slope >= 0), a pair repeats, or any of the 15 pairs is missing.
  static Result<DacTable> parse(std::string_view text, std::string name);
  static Result<DacTable> load(const std::string& path);
  // deploy/dac/thm_fgm_dac_corrections.txt, compiled in.
  static const DacTable& builtin();

  // REQUIRES: probe < kNumProbes, component < 3.
  const DacParams& at(size_t probe, size_t component) const { return p_[probe][component]; }
  const std::string& name() const { return name_; }

 private:
  std::array<std::array<DacParams, 3>, kNumProbes> p_{};
  std::string name_;
};

// One step of the algorithm for sample i: the new correction given the
// current one. FGH/FGE read b[i-2], b[i-1], b[i]; FGL reads b[i-1], b[i],
// b[i+1] (and the FGL rate f). Exposed for the hand-worked tests.
int32_t dac_step(DataType type, const DacParams& p, double fgl_rate, int32_t corr, int64_t b_im2, int64_t b_im1,
                 int64_t b_i, int64_t b_ip1);

class DacSeries {
 public:
  // REQUIRES: called before the first push (and again after reset() if the
  // data type changes).
  void configure(DataType type, const DacParams& p) {
    type_ = type;
    p_ = p;
  }
  void reset();
  // Feeds the next raw sample. `rate` is taken as the FGL f at the series'
  // first sample (the mission takes f from the series' first two samples).
  // Returns the final correction of the previous sample (0 if there is none).
  int32_t push(int32_t b, double rate);
  // The correction of the newest sample without its successor (see above).
  int32_t provisional() const;

  struct Run {
    size_t corrections = 0;  // samples given a non-zero final correction
    uint64_t jumps = 0;
  };
  // push() over a run of samples, in place: every sample but the last gets
  // its final correction added; the last is left raw (see provisional()).
  // `first_final` (if not null) receives the final correction of the sample
  // before b[0], which the caller has already emitted.
  Run run(std::span<int32_t> b, double rate, int32_t* first_final);

  uint64_t samples() const { return n_; }
  // Times the correction became non-zero (a jump corrected).
  uint64_t jumps() const { return jumps_; }

 private:
  template <DataType kType>
  Run run_typed(std::span<int32_t> b, double rate, int32_t* first_final);
  template <DataType kType>
  Run run_slow(std::span<int32_t> b, double rate, int32_t* first_final);
  // The fast path far from the threshold; returns false when it does not apply.
  template <DataType kType>
  bool run_steady(std::span<int32_t> b, Run* r, int32_t* first_final);

  DataType type_ = DataType::kFgl;
  DacParams p_{};
  double f_ = 0.0;
  int64_t h1_ = 0, h2_ = 0;  // the two newest raw samples, h2_ the newest
  uint64_t n_ = 0;
  int32_t corr_ = 0;    // after the last committed step
  int32_t newest_ = 0;  // FGH/FGE: the step result of the newest sample
  uint64_t jumps_ = 0;
};

// Adds a correction to a count, saturating at the int32 range.
int32_t add_correction(int32_t b, int32_t s);

// The daemon's state: one DacSeries per probe, data type and component,
// carried from frame to frame.
class DacState {
 public:
  explicit DacState(const DacTable& table = DacTable::builtin());
  // Forgets the series of every data type of `probe` (a source restart).
  void reset_probe(size_t probe);

  struct FrameResult {
    size_t corrections = 0;  // component samples given a non-zero correction
    uint64_t jumps = 0;      // jumps that began in this frame
  };
  // The frame rule: corrects b1, b2, b3 in place; every sample but the
  // frame's last gets its final correction, the last its provisional one.
  // REQUIRES: probe < kNumProbes; b1, b2, b3 of equal size.
  FrameResult correct_frame(size_t probe, DataType type, double rate, std::span<int32_t> b1, std::span<int32_t> b2,
                            std::span<int32_t> b3);

 private:
  DacSeries& series(size_t probe, DataType type, size_t comp) {
    return s_[(probe * 3 + static_cast<size_t>(type)) * 3 + comp];
  }
  std::array<DacSeries, kNumProbes * 3 * 3> s_{};
};

}  // namespace fgmcal
