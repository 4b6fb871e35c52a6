#include "details/reload_watcher.h"

#include <dirent.h>
#include <sys/stat.h>

#include <cstdio>
#include <cstring>

namespace fgmcal::details {
namespace {

uint64_t mix(uint64_t h) {  // splitmix64's finaliser
  h ^= h >> 30;
  h *= 0xbf58476d1ce4e5b9ULL;
  h ^= h >> 27;
  h *= 0x94d049bb133111ebULL;
  return h ^ (h >> 31);
}

// A hash of `path`'s (mtime, size, inode, name), and for a directory of its
// entries' and their subdirectories' (a few levels: the mission's
// th?/l1/fgm/0000/spin_cal/), summed so that the listing order does not
// matter. Stack buffers only: the poll allocates nothing (PipelineAlloc).
uint64_t describe(const char* path, int depth) {
  struct stat st {};
  uint64_t h = 0x9e3779b97f4a7c15ULL;
  for (const char* c = path; *c; ++c) h = mix(h ^ static_cast<unsigned char>(*c));
  if (::stat(path, &st) != 0) return mix(h ^ 1);
  h = mix(h ^ static_cast<uint64_t>(st.st_mtim.tv_sec));
  h = mix(h ^ static_cast<uint64_t>(st.st_mtim.tv_nsec));
  h = mix(h ^ static_cast<uint64_t>(st.st_size));
  h = mix(h ^ static_cast<uint64_t>(st.st_ino));
  if (!S_ISDIR(st.st_mode) || depth == 0) return h;
  if (DIR* d = ::opendir(path)) {
    char child[4096];
    while (const dirent* e = ::readdir(d)) {
      if (std::strcmp(e->d_name, ".") == 0 || std::strcmp(e->d_name, "..") == 0) continue;
      if (std::snprintf(child, sizeof child, "%s/%s", path, e->d_name) >= static_cast<int>(sizeof child)) continue;
      h += describe(child, depth - 1);
    }
    ::closedir(d);
  }
  return h;
}

}  // namespace

ReloadWatcher::ReloadWatcher(std::string path, int poll_ms, Load load, Report report)
    : path_(std::move(path)), poll_ms_(poll_ms), load_(std::move(load)), report_(std::move(report)) {}

ReloadWatcher::~ReloadWatcher() {
  stop();
}

uint64_t ReloadWatcher::signature() const {
  return describe(path_.c_str(), 5);
}

void ReloadWatcher::try_load(bool initial) {
  auto r = load_();
  report_(r.is_ok(), initial, r.is_ok() ? r.value() : r.status().message());
}

bool ReloadWatcher::initial_load() {
  pending_ = handled_ = signature();
  auto r = load_();
  report_(r.is_ok(), true, r.is_ok() ? r.value() : r.status().message());
  return r.is_ok();
}

void ReloadWatcher::poll_once() {
  const uint64_t s = signature();
  // Taken once unchanged since the previous poll: a writer is not caught half-way.
  if (s != pending_) {
    pending_ = s;
    return;
  }
  if (s != handled_) {
    handled_ = s;
    try_load(false);
  }
}

void ReloadWatcher::start() {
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
    } catch (const std::exception& e) {  // (bad_alloc): the version in service stays; reported
      try {
        report_(false, false, std::string("watcher stopped: ") + e.what() + "; " + path_ + " is no longer reloaded");
      } catch (...) {  // the message itself could not be made
      }
    }
  });
}

void ReloadWatcher::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

}  // namespace fgmcal::details
