// The cal files in service, hot-reloaded by the pipeline's ReloadWatcher
// (reload_watcher.h): one entry per probe's file, each parsed OFF the hot
// path and handed to the worker through a Registry<const CalFiles>. A file
// that fails to parse, is empty, lacks its final newline (still being
// written) or is deleted leaves the previous version in service; the failure
// is logged once per change and counted. A change is taken once the file's
// (mtime, size, inode) has stayed the same for the stability window, so a
// slow writer is not caught half-way (writers that replace the file by
// rename are never seen half-way at all).
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <string>

#include "fgmcal/cal_file.h"
#include "fgmcal/daemon_counters.h"
#include "fgmcal/frame_calibrator.h"
#include "fgmcal/registry.h"
#include "fgmcal/reload_watcher.h"

namespace fgmcal {

// Every probe's cal file in service (null: none), replaced whole on a reload.
struct CalFiles {
  std::array<std::shared_ptr<const CalSnapshot>, kNumProbes> probe{};
};
using CalRegistry = Registry<const CalFiles>;

// Returns probe's snapshot in service (null: none). Any thread.
std::shared_ptr<const CalSnapshot> cal_in_service(const CalRegistry& reg, size_t probe);

// Log sink: (is_error, message). Keeps this unit free of a logging library.
using CalLogFn = std::function<void(bool, const std::string&)>;

struct CalWatchOptions {
  bool bz_drift_probe_e_only = false;  // the mission's token rule for 16-token lines (CalParseOptions)
};

// Adds one entry per probe's file in `dir` to `watcher` and loads those
// present (a missing one is not an error at start-up). Counts the re-reads
// after start-up in counters.reloads_ok / reloads_failed (and per probe) and
// publishes each version in counters.cal_version. Returns the number of
// probes with a cal file in service. `reg`, `counters` outlive the watcher.
// REQUIRES: before watcher.start().
size_t watch_cal_files(ReloadWatcher& watcher, const std::string& dir, CalRegistry& reg, DaemonCounters& counters,
                       CalLogFn log, CalWatchOptions opts = {});

}  // namespace fgmcal
