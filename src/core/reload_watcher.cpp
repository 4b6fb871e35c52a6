#include "fgmcal/reload_watcher.h"

#include <dirent.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/inotify.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace fgmcal {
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

uint64_t signature(const std::string& path) {
  return describe(path.c_str(), 5);
}

// The inode of `path` if it is a regular file, else 0.
uint64_t file_inode(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) ? static_cast<uint64_t>(st.st_ino) : 0;
}

bool is_dir(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// The directory whose inotify events cover `path`: itself for a directory,
// else its parent (a file replaced by a rename is an event of the directory).
std::string watched_dir(const std::string& path) {
  if (is_dir(path)) return path;
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

}  // namespace

ReloadWatcher::ReloadWatcher(int poll_ms, std::chrono::milliseconds stable) : poll_ms_(poll_ms), stable_(stable) {}

ReloadWatcher::~ReloadWatcher() {
  stop();
}

bool ReloadWatcher::add(std::string path, Load load, Report report, bool load_now) {
  Entry e;
  e.path = std::move(path);
  e.load = std::move(load);
  e.report = std::move(report);
  e.pending = e.handled = signature(e.path);
  e.inode = file_inode(e.path);
  deep_ = deep_ || is_dir(e.path);
  bool ok = true;
  if (load_now) {
    auto r = e.load();
    ok = r.is_ok();
    e.report(ok, true, ok ? r.value() : r.status().message());
  }
  entries_.push_back(std::move(e));
  return ok;
}

bool ReloadWatcher::any_pending() const {
  for (const Entry& e : entries_)
    if (e.pending != e.handled) return true;
  return false;
}

void ReloadWatcher::take(Entry& e, uint64_t sig, uint64_t inode) {
  e.handled = sig;
  e.inode = inode;
  auto r = e.load();
  e.report(r.is_ok(), false, r.is_ok() ? r.value() : r.status().message());
}

void ReloadWatcher::poll_once() {
  // The thread's poll and a caller's (the ZAP handler before a handshake) take turns.
  std::lock_guard<std::mutex> lock(poll_mu_);
  const auto now = std::chrono::steady_clock::now();
  for (Entry& e : entries_) {
    const uint64_t s = signature(e.path);
    if (s != e.pending) {
      e.pending = s;  // changed (again): the stability clock restarts
      e.pending_since = now;
      // A file replaced by a rename (a new inode where there was a file) is
      // complete by construction: taken at once, the window is for writers
      // seen half-way.
      const uint64_t inode = file_inode(e.path);
      if (s != e.handled && e.inode != 0 && inode != 0 && inode != e.inode) take(e, s, inode);
      continue;
    }
    // Taken once a new signature has stayed the same for the window.
    if (s != e.handled && now - e.pending_since >= stable_) take(e, s, file_inode(e.path));
  }
}

void ReloadWatcher::start() {
  stop_.store(false);
  inotify_fd_ = inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
  bool watched = inotify_fd_ >= 0;
  for (const Entry& e : entries_) {
    constexpr uint32_t kEvents =
        IN_CLOSE_WRITE | IN_MOVED_TO | IN_MOVED_FROM | IN_CREATE | IN_DELETE | IN_MODIFY | IN_ATTRIB;
    if (watched && inotify_add_watch(inotify_fd_, watched_dir(e.path).c_str(), kEvents) < 0) watched = false;
  }
  if (!watched && inotify_fd_ >= 0) {
    ::close(inotify_fd_);
    inotify_fd_ = -1;  // polling (a directory missing, no inotify, or out of watches)
  }
  wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  thread_ = std::thread([this] {
    try {
      run();
    } catch (const std::exception& e) {  // (bad_alloc): the versions in service stay; each owner is told
      std::lock_guard<std::mutex> lock(poll_mu_);
      for (Entry& en : entries_) {
        try {
          en.report(false, false,
                    std::string("watcher stopped: ") + e.what() + "; " + en.path + " is no longer reloaded");
        } catch (...) {  // the message itself could not be made
        }
      }
    }
  });
}

void ReloadWatcher::stop() {
  // seq_cst store, read by the thread after poll() returns (the eventfd's write wakes it).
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

void ReloadWatcher::run() {
  char buf[4096];
  // Half a period between polls while a change is pending: a change is taken
  // between stable and stable + poll_ms/2 after its last write. Idle with
  // inotify covering every entry, events wake the thread and the poll runs
  // once a second only as a safety net: an idle daemon wakes 1/s, not 20/s.
  const int step = poll_ms_ / 2 > 0 ? poll_ms_ / 2 : 1;
  while (!stop_.load()) {
    // entries_' signatures are read under the lock: a caller's poll_once may run meanwhile.
    std::unique_lock<std::mutex> lock(poll_mu_);
    const bool pending = any_pending();
    lock.unlock();
    const int idle = inotify_fd_ >= 0 && !deep_ ? 1000 : poll_ms_;
    const int timeout = pending ? step : idle;
    struct pollfd pfd[2] = {{inotify_fd_, POLLIN, 0}, {wake_fd_, POLLIN, 0}};
    if (::poll(pfd, 2, timeout) > 0 && inotify_fd_ >= 0 && (pfd[0].revents & POLLIN)) {
      // An event only shortens the wait; the stat-based poll decides.
      while (::read(inotify_fd_, buf, sizeof buf) > 0) {
      }
    }
    if (stop_.load()) break;
    poll_once();
  }
}

}  // namespace fgmcal
