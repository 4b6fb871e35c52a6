#include "fgmcal/async_writer.h"

#include <utility>

#include "fgmcal/check.h"

namespace fgmcal {

WriterLane::WriterLane(size_t depth) : queue_(depth < 1 ? 1 : depth), thread_([this] { loop(); }) {}

WriterLane::~WriterLane() {
  (void)finish();
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void WriterLane::begin(Sink sink) {
  std::lock_guard<std::mutex> lock(mu_);
  FGMCAL_DCHECK(queued_ == 0, "WriterLane::begin while writes are queued");
  sink_ = std::move(sink);
  error_.clear();
}

Status WriterLane::write(const char* a, size_t na, const char* b, size_t nb) {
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

Status WriterLane::finish() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return queued_ == 0; });
  return error_.empty() ? Status::ok() : Status::io_error("output: write failed: " + error_);
}

void WriterLane::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    cv_.wait(lock, [this] { return stop_ || queued_ > 0; });
    if (queued_ > 0) {
      // The slot stays queued while it is written: write() cannot reuse it,
      // and begin() (which needs nothing queued) cannot change the sink.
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

void WriterLanes::Return::operator()(WriterLane* lane) const {
  std::lock_guard<std::mutex> lock(owner->mu_);
  owner->free_.push_back(lane);
}

WriterLanes::Lease WriterLanes::acquire() {
  std::lock_guard<std::mutex> lock(mu_);
  if (free_.empty()) {
    all_.push_back(std::make_unique<WriterLane>(depth_));
    free_.push_back(all_.back().get());
  }
  WriterLane* lane = free_.back();
  free_.pop_back();
  return Lease(lane, Return{this});
}

size_t WriterLanes::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return all_.size();
}

AsyncWriter::AsyncWriter(Sink sink, size_t depth)
    : own_(std::make_unique<WriterLane>(depth)), borrowed_(nullptr, WriterLanes::Return{nullptr}), lane_(own_.get()) {
  lane_->begin(std::move(sink));
}

AsyncWriter::AsyncWriter(Sink sink, WriterLanes::Lease lane) : borrowed_(std::move(lane)), lane_(borrowed_.get()) {
  lane_->begin(std::move(sink));
}

AsyncWriter::~AsyncWriter() {
  // Every write done before the lane is given back (or stopped): the caller's
  // buffers and sink may go once this returns.
  (void)lane_->finish();
  lane_->begin(nullptr);
}

}  // namespace fgmcal
