// AsyncWriter: buffers written by a thread of their own, so the kernel's
// copy of one buffer overlaps the making of the next (`fgmcal apply`'s
// calibrated CSV into its FILE: a quarter of its time; HAPI binary into its
// socket: half). One write in flight: write() waits for the previous one, so
// the caller may fill any buffer but the one last handed over.
// Thread-safety: write() and finish() from one thread; the sink is called
// from the writer's thread only, one call at a time.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "fgmcal/status.h"

namespace fgmcal {

class AsyncWriter {
 public:
  // Writes all of [p, p + n) or returns why not ("" when written).
  using Sink = std::function<std::string(const char* p, size_t n)>;
  explicit AsyncWriter(Sink sink);
  ~AsyncWriter();
  AsyncWriter(const AsyncWriter&) = delete;
  AsyncWriter& operator=(const AsyncWriter&) = delete;

  // Waits for the previous write, then hands over [a, a + na) and
  // [b, b + nb), written in that order. REQUIRES: both stay unchanged until
  // the next write() or finish() returns. Returns the first write error so
  // far ("output: write failed: <reason>"); after one, nothing more is written.
  Status write(const char* a, size_t na, const char* b, size_t nb);
  // Waits for the write in flight; returns the first error of any write.
  Status finish();

 private:
  void loop();

  const Sink sink_;
  std::mutex mu_;
  std::condition_variable cv_;
  // Guarded by mu_:
  const char* piece_[2] = {nullptr, nullptr};
  size_t len_[2] = {0, 0};
  bool busy_ = false;
  bool stop_ = false;
  std::string error_;  // the first failed write's reason

  std::thread thread_;  // last: started once the members above exist
};

}  // namespace fgmcal
