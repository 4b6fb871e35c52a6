// Doorbell: how one thread sleeps until another has work for it, without
// polling (a Linux futex on a 32-bit counter).
//
// The waiter: `const uint32_t seen = bell.arm();` then re-checks its own
// condition (ring non-empty, ...) and only if it still holds calls
// `bell.wait(seen, timeout)`; then `bell.disarm()`. The ringer makes its
// change visible, then calls `ring()`. arm()'s store and ring()'s counter
// increment are both seq_cst, so either ring() sees the waiter armed and
// wakes it, or the waiter's re-check sees the change (Dekker); the futex
// compares the counter with `seen` atomically, so a ring between the re-check
// and the sleep is not lost. ring() costs one atomic add and one load when
// nobody waits, and a syscall (~1 us) only when somebody does.
//
// Thread-safety: one waiter thread, any number of ringers.
#pragma once

#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <ctime>

namespace fgmcal::details {

class Doorbell {
 public:
  // Waiter: announces it may sleep; returns the counter to pass to wait().
  uint32_t arm() {
    armed_.store(true, std::memory_order_seq_cst);
    return count_.load(std::memory_order_seq_cst);
  }
  void disarm() { armed_.store(false, std::memory_order_relaxed); }

  // Waiter: sleeps until ring() moved the counter past `seen`, or `timeout`
  // passed, or a spurious wake-up. REQUIRES: arm() returned `seen`.
  void wait(uint32_t seen, std::chrono::nanoseconds timeout) {
    const auto ns = timeout.count();
    timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
    // FUTEX_WAIT returns at once if the counter is no longer `seen`.
    syscall(SYS_futex, reinterpret_cast<uint32_t*>(&count_), FUTEX_WAIT_PRIVATE, seen, &ts, nullptr, 0);
  }

  // Ringer: wakes the waiter if it is (about to be) asleep.
  void ring() {
    count_.fetch_add(1, std::memory_order_seq_cst);
    if (armed_.load(std::memory_order_seq_cst)) {
      syscall(SYS_futex, reinterpret_cast<uint32_t*>(&count_), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr, 0);
    }
  }

 private:
  static_assert(sizeof(std::atomic<uint32_t>) == sizeof(uint32_t) && std::atomic<uint32_t>::is_always_lock_free,
                "the futex word must be the atomic itself");
  std::atomic<uint32_t> count_{0};
  std::atomic<bool> armed_{false};
};

}  // namespace fgmcal::details
