#include "fgmcal/async_writer.h"

#include <utility>

namespace fgmcal {

AsyncWriter::AsyncWriter(Sink sink, size_t depth)
    : sink_(std::move(sink)), queue_(depth < 1 ? 1 : depth), thread_([this] { loop(); }) {}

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
  cv_.wait(lock, [this] { return queued_ < queue_.size(); });
  Pieces& slot = queue_[(head_ + queued_) % queue_.size()];
  slot.p[0] = a;
  slot.p[1] = b;
  slot.n[0] = na;
  slot.n[1] = nb;
  ++queued_;
  const std::string error = error_;
  lock.unlock();
  cv_.notify_all();
  return error.empty() ? Status::ok() : Status::io_error("output: write failed: " + error);
}

Status AsyncWriter::finish() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return queued_ == 0; });
  return error_.empty() ? Status::ok() : Status::io_error("output: write failed: " + error_);
}

void AsyncWriter::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    cv_.wait(lock, [this] { return stop_ || queued_ > 0; });
    if (queued_ > 0) {
      // The slot stays queued while it is written: write() cannot reuse it.
      const Pieces w = queue_[head_];
      const bool failed = !error_.empty();
      lock.unlock();
      std::string why;
      // After a failure nothing more is written (the output is incomplete anyway).
      for (int k = 0; k < 2 && !failed && why.empty(); ++k)
        if (w.n[k] > 0) why = sink_(w.p[k], w.n[k]);
      lock.lock();
      if (error_.empty()) error_ = why;
      head_ = (head_ + 1) % queue_.size();
      --queued_;
      cv_.notify_all();
      continue;
    }
    if (stop_) return;
  }
}

}  // namespace fgmcal
