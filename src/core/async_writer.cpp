#include "fgmcal/async_writer.h"

#include <utility>

namespace fgmcal {

AsyncWriter::AsyncWriter(Sink sink) : sink_(std::move(sink)), thread_([this] { loop(); }) {}

AsyncWriter::~AsyncWriter() {
  (void)finish();
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

Status AsyncWriter::write(const char* a, size_t na, const char* b, size_t nb) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return !busy_; });
  piece_[0] = a;
  piece_[1] = b;
  len_[0] = na;
  len_[1] = nb;
  busy_ = true;
  const std::string error = error_;
  lock.unlock();
  cv_.notify_all();
  return error.empty() ? Status::ok() : Status::io_error("output: write failed: " + error);
}

Status AsyncWriter::finish() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return !busy_; });
  return error_.empty() ? Status::ok() : Status::io_error("output: write failed: " + error_);
}

void AsyncWriter::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    cv_.wait(lock, [this] { return stop_ || busy_; });
    if (busy_) {
      const char* p[2] = {piece_[0], piece_[1]};
      const size_t n[2] = {len_[0], len_[1]};
      const bool failed = !error_.empty();
      lock.unlock();
      std::string why;
      // After a failure nothing more is written (the output is incomplete anyway).
      for (int k = 0; k < 2 && !failed && why.empty(); ++k)
        if (n[k] > 0) why = sink_(p[k], n[k]);
      lock.lock();
      if (error_.empty()) error_ = why;
      busy_ = false;
      cv_.notify_all();
      continue;
    }
    if (stop_) return;
  }
}

}  // namespace fgmcal
