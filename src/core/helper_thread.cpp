#include "fgmcal/helper_thread.h"

namespace fgmcal {

HelperThread::HelperThread() {
  if (std::thread::hardware_concurrency() < 2) return;  // b after a, on the caller
  try {
    thread_ = std::thread([this] { loop(); });
  } catch (const std::system_error&) {
    // No thread to be had (a limit reached): the caller runs both halves.
  }
}

HelperThread::~HelperThread() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void HelperThread::post(void (*fn)(void*), void* ctx) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    fn_ = fn;
    ctx_ = ctx;
    busy_ = true;
  }
  cv_.notify_all();
}

void HelperThread::wait() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return !busy_; });
}

void HelperThread::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  while (true) {
    cv_.wait(lock, [this] { return stop_ || fn_ != nullptr; });
    if (stop_) return;
    void (*fn)(void*) = fn_;
    void* ctx = ctx_;
    fn_ = nullptr;
    lock.unlock();
    fn(ctx);
    lock.lock();
    busy_ = false;
    cv_.notify_all();
  }
}

}  // namespace fgmcal
