// What the worker takes from the pipeline's reload watcher besides the cal files: the
// attitude (GSE/GSM), the spin model and the spin-harmonic tables with their shadows. Each
// version is built whole by the watcher and handed over through a Registry; the
// worker is then its only user (the tables' source keeps a month memo).
#pragma once

#include <optional>

#include "fgmcal/coordinates.h"
#include "fgmcal/registry.h"
#include "fgmcal/spin_harmonic_source.h"
#include "fgmcal/state_cdf.h"

namespace fgmcal::details {

struct HarmonicsInService {
  explicit HarmonicsInService(std::string path) : source(std::move(path)) {}
  SpinHarmonicSource source;
  std::optional<ShadowIntervals> shadows;
};

using AttitudeRegistry = Registry<const Attitude>;
// Each probe's spin model (null: none), built whole from spin_model.file.
using SpinModelRegistry = Registry<const SpinModels>;
using HarmonicsRegistry = Registry<HarmonicsInService>;

}  // namespace fgmcal::details
