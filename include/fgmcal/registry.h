// Registry<T>: the one hand-off of a version in service from the thread that
// loads it (a ReloadWatcher's, reload_watcher.h) to the threads that use it
// (the daemon's worker, the ZAP handler). The loader builds a version whole
// and set()s it; a reader polls generation() and takes the mutex only when
// it changed, so the per-frame cost is one acquire load.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>

namespace fgmcal {

// Thread-safety: set() and get() from any thread; generation() is lock-free.
template <typename T>
class Registry {
 public:
  // Returns the number of set() calls so far.
  uint64_t generation() const { return generation_.load(std::memory_order_acquire); }
  // Returns the version in service (null: none yet).
  std::shared_ptr<T> get() const {
    std::lock_guard<std::mutex> lock(mu_);
    return value_;
  }
  void set(std::shared_ptr<T> v) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      value_ = std::move(v);
    }
    // release: a reader that sees the new generation (acquire) also sees the new pointer.
    generation_.fetch_add(1, std::memory_order_release);
  }

 private:
  mutable std::mutex mu_;
  std::shared_ptr<T> value_;
  std::atomic<uint64_t> generation_{0};
};

}  // namespace fgmcal
