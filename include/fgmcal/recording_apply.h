// `fgmcal apply` on a recording of RawFrames: every frame is validated and
// calibrated by the same functions fgmcald uses (check_raw_frame,
// FrameCalibrator, SequenceTracker), so the offline result is bit-identical
// to the live one, the DAC correction's frame rule included.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "fgmcal/cal_math.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/offline_products.h"
#include "fgmcal/spin_harmonics.h"
#include "fgmcal/spin_model.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct RecordingApplyArgs {
  std::string in, out;
  std::string cal_file;  // one cal file for every probe, or
  std::string cal_dir;   // th?_fgmcal.txt per probe
  bool out_recording = false;
  CalOptions opts;
  const DacTable* dac_table = nullptr;  // nullptr: the built-in table
  int probe = -1;                       // probe of cal_file when its name does not say (-1: from the name)
  size_t max_samples = 1 << 22;
  ProductOptions products;     // --coordinates, --attitude, --spin-fits (CSV output; spin fits for either)
  std::string spin_harmonics;  // --spin-harmonics PATH ("" = off)
  const ShadowIntervals* shadows = nullptr;  // --shadows
  // --state: the state files (or directories); each probe's spin model is the
  // phase reference of every frame of that probe.
  std::vector<std::string> state;
  SpinModelOptions spin_model_opts;
};

// Writes SSL as CSV or as an SslFrame recording. Frames the daemon would
// reject are skipped and counted in the summary printed to stderr.
// `product_stats` (may be null) receives what the products met.
Status apply_recording(const RecordingApplyArgs& a, ProductStats* product_stats = nullptr);

}  // namespace fgmcal
