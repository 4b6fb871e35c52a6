#include "cal_registry.h"

#include <sys/stat.h>

#include <fstream>
#include <sstream>

namespace fgmcal {

std::shared_ptr<const CalSnapshot> cal_in_service(const CalRegistry& reg, size_t probe) {
  const auto files = reg.get();
  return files ? files->probe[probe] : nullptr;
}

namespace {

// The text of a complete cal file, or why not.
Result<std::string> read_complete(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  if (!in) return Status::io_error(path + ": cannot read");
  if (text.empty()) return Status::parse_error(path + ": empty file");
  if (text.back() != '\n') return Status::parse_error(path + ": no final newline (incomplete or still being written)");
  return text;
}

bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// One probe's file: what its entry's load and report share.
struct ProbeFile {
  size_t probe;
  std::string path;
  CalRegistry& reg;
  DaemonCounters& counters;
  CalLogFn log;
  CalWatchOptions opts;
  uint64_t version = 0;

  Result<std::string> load() {
    if (!exists(path)) return Status::io_error(path + ": deleted");
    auto text = read_complete(path);
    if (!text.is_ok()) return text.status();
    CalParseOptions po;
    po.probe = static_cast<int>(probe);
    po.bz_drift_probe_e_only = opts.bz_drift_probe_e_only;
    auto parsed = CalFile::parse(text.value(), path, po);
    if (!parsed.is_ok()) return parsed.status();
    auto snap = std::make_shared<CalSnapshot>();
    snap->file = std::move(parsed.value());
    snap->version = ++version;
    snap->file_name = cal_file_name(probe);
    const size_t n = snap->file.size();
    // The watcher's thread is the only writer: a copy with this probe replaced.
    auto files = std::make_shared<CalFiles>();
    if (const auto cur = reg.get()) *files = *cur;
    files->probe[probe] = std::move(snap);
    reg.set(std::move(files));
    // release: a reader that sees the version (the receiver's acceptance) finds the snapshot in the registry.
    counters.cal_version[probe].store(version, std::memory_order_release);
    return path + ": version " + std::to_string(version) + " in service, " + std::to_string(n) + " records";
  }

  void report(bool ok, bool initial, const std::string& m) {
    if (initial && !ok && !exists(path)) return;  // no file at start-up: the probe has none, nothing to say
    if (!initial) {
      (ok ? counters.reloads_ok : counters.reloads_failed).fetch_add(1, std::memory_order_relaxed);
      (ok ? counters.reloads_ok_per_probe : counters.reloads_failed_per_probe)[probe].fetch_add(
          1, std::memory_order_relaxed);
    }
    if (ok) {
      log(false, m);
      return;
    }
    const auto current = cal_in_service(reg, probe);
    log(true, m + (current ? "; keeping version " + std::to_string(current->version) + " in service"
                           : "; probe has no cal file"));
  }
};

}  // namespace

size_t watch_cal_files(ReloadWatcher& watcher, const std::string& dir, CalRegistry& reg, DaemonCounters& counters,
                       CalLogFn log, CalWatchOptions opts) {
  size_t loaded = 0;
  for (size_t p = 0; p < kNumProbes; ++p) {
    auto f = std::make_shared<ProbeFile>(ProbeFile{p, cal_file_path(dir, p), reg, counters, log, opts});
    const std::string path = f->path;
    if (watcher.add(
            path, [f] { return f->load(); },
            [f](bool ok, bool initial, const std::string& m) { f->report(ok, initial, m); }))
      ++loaded;
  }
  return loaded;
}

}  // namespace fgmcal
