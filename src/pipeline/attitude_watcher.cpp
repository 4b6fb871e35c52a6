#include "attitude_watcher.h"

#include <sys/stat.h>

namespace fgmcal {

std::shared_ptr<const Attitude> AttitudeRegistry::get() const {
  std::lock_guard<std::mutex> lock(mu_);
  return att_;
}

void AttitudeRegistry::set(std::shared_ptr<const Attitude> a) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    att_ = std::move(a);
  }
  // release: a reader that sees the new generation also sees the new pointer.
  generation_.fetch_add(1, std::memory_order_release);
}

AttitudeWatcher::AttitudeWatcher(std::string path, int poll_ms, AttitudeRegistry& reg, DaemonCounters& counters,
                                 CalLogFn log)
    : path_(std::move(path)), poll_ms_(poll_ms), reg_(reg), counters_(counters), log_(std::move(log)) {}

AttitudeWatcher::~AttitudeWatcher() {
  stop();
}

AttitudeWatcher::Sig AttitudeWatcher::stat_file() const {
  Sig s;
  struct stat st {};
  if (::stat(path_.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return s;
  s.exists = true;
  s.mtime_ns = static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  s.size = static_cast<int64_t>(st.st_size);
  s.ino = static_cast<uint64_t>(st.st_ino);
  return s;
}

void AttitudeWatcher::try_load(const Sig& sig) {
  handled_ = sig;
  const std::string keep =
      version_ ? "; keeping version " + std::to_string(version_) + " in service" : "; no attitude in service";
  auto a = Attitude::load(path_);
  if (!a.is_ok()) {
    counters_.attitude_reloads_failed.fetch_add(1, std::memory_order_relaxed);
    log_(true, a.status().message() + keep);
    return;
  }
  const size_t rows = a.value().size();
  reg_.set(std::make_shared<const Attitude>(std::move(a.value())));
  if (++version_ > 1) counters_.attitude_reloads_ok.fetch_add(1, std::memory_order_relaxed);
  counters_.attitude_version.store(version_, std::memory_order_relaxed);
  log_(false,
       path_ + ": attitude version " + std::to_string(version_) + " in service, " + std::to_string(rows) + " rows");
}

bool AttitudeWatcher::initial_load() {
  const Sig s = stat_file();
  pending_ = s;
  try_load(s);
  return reg_.get() != nullptr;
}

void AttitudeWatcher::poll_once() {
  const Sig s = stat_file();
  // Taken once unchanged since the previous poll: a writer is not caught half-way.
  if (!(s == pending_)) {
    pending_ = s;
    return;
  }
  if (!(s == handled_)) try_load(s);
}

void AttitudeWatcher::start() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = false;
  }
  thread_ = std::thread([this] {
    try {
      std::unique_lock<std::mutex> lock(mu_);
      while (!cv_.wait_for(lock, std::chrono::milliseconds(poll_ms_), [this] { return stop_; })) {
        lock.unlock();
        poll_once();
        lock.lock();
      }
    } catch (const std::exception& e) {  // (bad_alloc): the version in service stays; counted and logged
      counters_.attitude_reloads_failed.fetch_add(1, std::memory_order_relaxed);
      try {
        log_(true, std::string("attitude watcher stopped: ") + e.what() + "; the attitude is no longer reloaded");
      } catch (...) {  // the message itself could not be made: the count says it
      }
    }
  });
}

void AttitudeWatcher::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

}  // namespace fgmcal
