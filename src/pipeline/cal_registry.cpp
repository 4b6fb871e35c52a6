#include "cal_registry.h"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/inotify.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

namespace fgmcal {

std::shared_ptr<const CalSnapshot> CalRegistry::get(size_t probe) const {
  std::lock_guard<std::mutex> lock(mu_);
  return snaps_[probe];
}

void CalRegistry::set(size_t probe, std::shared_ptr<const CalSnapshot> snap) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    snaps_[probe] = std::move(snap);
  }
  // release: a reader that sees the new generation also sees the new pointer.
  generation_.fetch_add(1, std::memory_order_release);
}

CalWatcher::CalWatcher(std::string dir, int poll_ms, CalRegistry& reg, DaemonCounters& counters, CalLogFn log,
                       int stable_ms)
    : dir_(std::move(dir)),
      poll_ms_(poll_ms),
      reg_(reg),
      counters_(counters),
      log_(std::move(log)),
      stable_ms_(stable_ms < 0 ? poll_ms : stable_ms) {
  for (size_t p = 0; p < kNumProbes; ++p) paths_[p] = cal_file_path(dir_, p);
}

CalWatcher::~CalWatcher() {
  stop();
}

CalWatcher::Sig CalWatcher::stat_file(size_t probe) const {
  Sig s;
  struct stat st {};
  if (::stat(paths_[probe].c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return s;
  s.exists = true;
  s.mtime_ns = static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  s.size = static_cast<int64_t>(st.st_size);
  s.ino = static_cast<uint64_t>(st.st_ino);
  return s;
}

void CalWatcher::try_load(size_t probe, const Sig& sig) {
  const std::string name = cal_file_name(probe);
  const std::string& path = paths_[probe];
  handled_[probe] = sig;
  const auto current = reg_.get(probe);
  const std::string keep =
      current ? "; keeping version " + std::to_string(current->version) + " in service" : "; probe has no cal file";
  if (!sig.exists) {
    if (current) {
      counters_.reloads_failed.fetch_add(1, std::memory_order_relaxed);
      counters_.reloads_failed_per_probe[probe].fetch_add(1, std::memory_order_relaxed);
      log_(true, path + ": deleted" + keep);
    }
    return;
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  std::string err;
  if (!in) {
    err = path + ": cannot read";
  } else if (text.empty()) {
    err = path + ": empty file";
  } else if (text.back() != '\n') {
    err = path + ": no final newline (incomplete or still being written)";
  } else {
    CalParseOptions po;
    po.probe = static_cast<int>(probe);
    po.bz_drift_probe_e_only = bz_drift_probe_e_only_;
    auto parsed = CalFile::parse(text, path, po);
    if (!parsed.is_ok()) {
      err = parsed.status().message();
    } else {
      auto snap = std::make_shared<CalSnapshot>();
      snap->file = std::move(parsed.value());
      snap->version = ++version_[probe];
      snap->file_name = name;
      const size_t n = snap->file.size();
      const uint64_t ver = snap->version;
      reg_.set(probe, std::move(snap));
      // release: a reader that sees the version (the receiver's acceptance) finds the snapshot in the registry.
      counters_.cal_version[probe].store(ver, std::memory_order_release);
      if (ver > 1) {
        counters_.reloads_ok.fetch_add(1, std::memory_order_relaxed);
        counters_.reloads_ok_per_probe[probe].fetch_add(1, std::memory_order_relaxed);
      }
      log_(false, path + ": version " + std::to_string(ver) + " in service, " + std::to_string(n) + " records");
      return;
    }
  }
  counters_.reloads_failed.fetch_add(1, std::memory_order_relaxed);
  counters_.reloads_failed_per_probe[probe].fetch_add(1, std::memory_order_relaxed);
  log_(true, err + keep);
}

size_t CalWatcher::initial_load() {
  size_t loaded = 0;
  for (size_t p = 0; p < kNumProbes; ++p) {
    const Sig s = stat_file(p);
    pending_[p] = s;
    if (s.exists) try_load(p, s);
    handled_[p] = s;
    if (reg_.get(p)) ++loaded;
  }
  return loaded;
}

void CalWatcher::poll_once() {
  const auto now = std::chrono::steady_clock::now();
  for (size_t p = 0; p < kNumProbes; ++p) {
    const Sig s = stat_file(p);
    if (!(s == pending_[p])) {
      pending_[p] = s;  // changed (again): restart the stability clock
      pending_since_[p] = now;
      continue;
    }
    // Act only on a new signature that has been stable long enough.
    if (!(s == handled_[p]) && now - pending_since_[p] >= std::chrono::milliseconds(stable_ms_)) try_load(p, s);
  }
}

void CalWatcher::start() {
  stop_.store(false);
  inotify_fd_ = inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
  if (inotify_fd_ >= 0 && inotify_add_watch(inotify_fd_, dir_.c_str(),
                                            IN_CLOSE_WRITE | IN_MOVED_TO | IN_MOVED_FROM | IN_CREATE | IN_DELETE |
                                                IN_MODIFY | IN_ATTRIB) < 0) {
    ::close(inotify_fd_);
    inotify_fd_ = -1;  // polling fallback (e.g. directory missing or no inotify)
  }
  wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  thread_ = std::thread([this] {
    try {
      run();
    } catch (const std::exception& e) {  // (bad_alloc): the versions in service stay; counted and logged
      counters_.reloads_failed.fetch_add(1, std::memory_order_relaxed);
      try {
        if (log_) log_(true, std::string("watcher stopped: ") + e.what() + "; cal files are no longer reloaded");
      } catch (...) {  // the message itself could not be made: the count says it
      }
    }
  });
}

void CalWatcher::stop() {
  stop_.store(true);
  if (wake_fd_ >= 0) {
    const uint64_t one = 1;
    (void)!::write(wake_fd_, &one, sizeof one);
  }
  if (thread_.joinable()) thread_.join();
  if (inotify_fd_ >= 0) ::close(inotify_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
  inotify_fd_ = wake_fd_ = -1;
}

void CalWatcher::run() {
  char buf[4096];
  // Half a period between polls while a change is pending: a change is taken
  // between stable_ms and stable_ms + poll_ms/2 after the last write. With
  // inotify and nothing pending, events wake the thread, and the stat poll
  // runs once a second only as a safety net (changes inotify cannot see,
  // e.g. on some network file systems): an idle daemon wakes 1/s here, not 20/s.
  const int step = poll_ms_ / 2 > 0 ? poll_ms_ / 2 : 1;
  while (!stop_.load()) {
    bool pending = false;
    for (size_t p = 0; p < kNumProbes; ++p) pending |= !(pending_[p] == handled_[p]);
    const int timeout = inotify_fd_ >= 0 && !pending ? 1000 : step;
    struct pollfd pfd[2] = {{inotify_fd_, POLLIN, 0}, {wake_fd_, POLLIN, 0}};
    if (::poll(pfd, 2, timeout) > 0 && inotify_fd_ >= 0 && (pfd[0].revents & POLLIN)) {
      // An event only shortens the wait; the stat-based poll decides.
      while (::read(inotify_fd_, buf, sizeof buf) > 0) {
      }
    }
    poll_once();
  }
}

}  // namespace fgmcal
