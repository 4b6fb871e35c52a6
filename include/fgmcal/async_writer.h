// AsyncWriter: buffers written by a thread of their own, so the kernel's
// copy of one buffer overlaps the making of the next (`fgmcal apply`'s
// calibrated CSV into its FILE: a quarter of its time). One thread for the
// writer's life: for a program's one output, not per request (the HAPI
// binary stream sends in place, hapi_binary.cpp says why). Up to `depth`
// writes are queued (one by default): write()
// waits while that many are not yet written, so with depth + 1 buffers in
// turn the caller always fills one the writer no longer reads.
// Thread-safety: write() and finish() from one thread; the sink is called
// from the writer's thread only, one call at a time.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fgmcal/status.h"

namespace fgmcal {

class AsyncWriter {
 public:
  // Writes all of [p, p + n) or returns why not ("" when written).
  using Sink = std::function<std::string(const char* p, size_t n)>;
  // REQUIRES: depth >= 1.
  explicit AsyncWriter(Sink sink, size_t depth = 1);
  ~AsyncWriter();
  AsyncWriter(const AsyncWriter&) = delete;
  AsyncWriter& operator=(const AsyncWriter&) = delete;

  // Waits until fewer than `depth` writes are queued, then queues [a, a + na)
  // and [b, b + nb), written in that order after every earlier write.
  // REQUIRES: both stay unchanged until `depth` more write()s or finish()
  // have returned. Returns the first write error so far ("output: write
  // failed: <reason>"); after one, nothing more is written.
  Status write(const char* a, size_t na, const char* b, size_t nb);
  // Waits until every queued write is done; returns the first error of any write.
  Status finish();

 private:
  struct Pieces {
    const char* p[2] = {nullptr, nullptr};
    size_t n[2] = {0, 0};
  };
  void loop();

  const Sink sink_;
  std::mutex mu_;
  std::condition_variable cv_;
  // Guarded by mu_:
  std::vector<Pieces> queue_;  // a ring of `depth` slots
  size_t head_ = 0;            // the oldest queued write (being written while queued_ > 0)
  size_t queued_ = 0;
  bool stop_ = false;
  std::string error_;  // the first failed write's reason

  std::thread thread_;  // last: started once the members above exist
};

}  // namespace fgmcal
