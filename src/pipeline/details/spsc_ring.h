// SpscRing<T>: a bounded lock-free single-producer/single-consumer ring of
// preallocated slots (after rigtorp/SPSCQueue).
//
// The producer fills a slot in place (write_slot + publish) and the consumer
// reads it in place (front + pop), so frames are never copied through the
// ring and nothing is allocated after construction. Indices live on separate
// cache lines, and each side keeps a cached copy of the other's index so the
// common case touches only its own line.
//
// Thread-safety: exactly one producer thread may call write_slot/publish and
// exactly one consumer thread front/pop; size_approx/capacity from any thread.
// Contracts: publish() and pop() REQUIRE a slot granted since the last call;
// checked by FGMCAL_DCHECK (debug and sanitizer builds).
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <new>

#include "fgmcal/check.h"

namespace fgmcal {

template <typename T>
class SpscRing {
 public:
  static constexpr size_t kCacheLine = 64;

  // Preallocates capacity + 1 slots (one stays empty to tell full from empty);
  // `init` is called once per slot, e.g. to reserve sample buffers.
  // REQUIRES: capacity >= 1.
  template <typename Init>
  SpscRing(size_t capacity, Init init) : slots_(capacity + 1), data_(new T[capacity + 1]) {
    FGMCAL_DCHECK(capacity >= 1, "a ring of capacity 0 is always full");
    for (size_t i = 0; i < slots_; ++i) init(data_[i]);
  }
  explicit SpscRing(size_t capacity) : SpscRing(capacity, [](T&) {}) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // Producer: the free slot to fill next, or nullptr iff the ring is full
  // ("full" is a value, not an error). The slot is not visible to the
  // consumer until publish().
  [[nodiscard]] T* write_slot() {
    const size_t w = write_.load(std::memory_order_relaxed);
    const size_t next = w + 1 == slots_ ? 0 : w + 1;
    if (next == read_cache_) {
      // acquire: the consumer's pop (release) happened-before we reuse the slot.
      read_cache_ = read_.load(std::memory_order_acquire);
      if (next == read_cache_) return nullptr;
    }
#if defined(FGMCAL_DCHECKS)
    write_granted_ = true;
#endif
    return &data_[w];
  }

  // Producer: makes the slot returned by the last write_slot() visible.
  // REQUIRES: write_slot() returned non-null since the last publish().
  void publish() {
#if defined(FGMCAL_DCHECKS)
    FGMCAL_DCHECK(write_granted_, "publish() without a slot from write_slot()");
    write_granted_ = false;
#endif
    const size_t w = write_.load(std::memory_order_relaxed);
    // release: the slot's contents are visible before the new index.
    write_.store(w + 1 == slots_ ? 0 : w + 1, std::memory_order_release);
  }

  // Consumer: the oldest published slot, or nullptr iff the ring is empty.
  [[nodiscard]] T* front() {
    const size_t r = read_.load(std::memory_order_relaxed);
    if (r == write_cache_) {
      write_cache_ = write_.load(std::memory_order_acquire);
      if (r == write_cache_) return nullptr;
    }
#if defined(FGMCAL_DCHECKS)
    read_granted_ = true;
#endif
    return &data_[r];
  }

  // Consumer: releases the slot returned by front() back to the producer.
  // REQUIRES: front() returned non-null since the last pop().
  void pop() {
#if defined(FGMCAL_DCHECKS)
    FGMCAL_DCHECK(read_granted_, "pop() without a slot from front()");
    read_granted_ = false;
#endif
    const size_t r = read_.load(std::memory_order_relaxed);
    read_.store(r + 1 == slots_ ? 0 : r + 1, std::memory_order_release);
  }

  // Number of published, unpopped slots; exact only when both sides are idle.
  size_t size_approx() const {
    const size_t w = write_.load(std::memory_order_acquire);
    const size_t r = read_.load(std::memory_order_acquire);
    return w >= r ? w - r : w + slots_ - r;
  }
  size_t capacity() const {
    return slots_ - 1;
  }

 private:
  const size_t slots_;
  std::unique_ptr<T[]> data_;
  alignas(kCacheLine) std::atomic<size_t> write_{0};
  alignas(kCacheLine) size_t read_cache_ = 0;  // producer's copy of read_
#if defined(FGMCAL_DCHECKS)
  bool write_granted_ = false;  // producer only: the REQUIRES of publish()
#endif
  alignas(kCacheLine) std::atomic<size_t> read_{0};
  alignas(kCacheLine) size_t write_cache_ = 0;  // consumer's copy of write_
#if defined(FGMCAL_DCHECKS)
  bool read_granted_ = false;  // consumer only: the REQUIRES of pop()
#endif
  char pad_[kCacheLine - sizeof(size_t)] = {};
};

}  // namespace fgmcal
