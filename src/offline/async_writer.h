// AsyncWriter: the calibrated CSV's batches written to their FILE by a
// thread of their own, so the kernel's copy of one batch (a quarter of
// `fgmcal apply`'s time) overlaps the parsing and calibration of the next.
// One write in flight: write() waits for the previous one, so the caller
// may fill any buffer but the one last handed over.
// Thread-safety: write() and finish() from one thread.
#pragma once

#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>

#include "fgmcal/status.h"

namespace fgmcal {

class AsyncWriter {
 public:
  explicit AsyncWriter(std::FILE* out);
  ~AsyncWriter();
  AsyncWriter(const AsyncWriter&) = delete;
  AsyncWriter& operator=(const AsyncWriter&) = delete;

  // Waits for the previous write, then hands over [a, a + na) and
  // [b, b + nb), written in that order. REQUIRES: both stay unchanged until
  // the next write() or finish() returns. Returns the previous write's error.
  Status write(const char* a, size_t na, const char* b, size_t nb);
  // Waits for the write in flight; returns the first error of any write.
  Status finish();

 private:
  void loop();

  std::FILE* const out_;
  std::mutex mu_;
  std::condition_variable cv_;
  // Guarded by mu_:
  const char* piece_[2] = {nullptr, nullptr};
  size_t len_[2] = {0, 0};
  bool busy_ = false;
  bool stop_ = false;
  std::string error_;  // the first failed write's errno text

  std::thread thread_;  // last: started once the members above exist
};

}  // namespace fgmcal
