#include "fgmcal/thread_pool.h"

#include <sched.h>

#include <algorithm>
#include <cstdlib>
#include <system_error>

namespace fgmcal {

ThreadPool::ThreadPool(unsigned threads) {
  threads_.reserve(threads);
  for (unsigned i = 0; i < threads; ++i) {
    try {
      threads_.emplace_back([this] { loop(); });
    } catch (const std::system_error&) {
      break;  // no thread to be had (a limit reached): the callers do more themselves
    }
  }
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> l(mu_);
    stop_ = true;
  }
  work_.notify_all();
  for (std::thread& t : threads_) t.join();
}

unsigned ThreadPool::width_for(const char* env, unsigned cpus) {
  if (env && *env) {
    char* end = nullptr;
    const long v = std::strtol(env, &end, 10);
    if (*end == '\0' && v >= 1 && v <= 64) return static_cast<unsigned>(v);
  }
  return std::max(1u, std::min(4u, cpus));
}

unsigned ThreadPool::available_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return static_cast<unsigned>(std::max(1, CPU_COUNT(&set)));
  return std::max(1u, std::thread::hardware_concurrency());
}

ThreadPool& ThreadPool::shared() {
  // Never destroyed: a thread of a static object's destructor could still
  // call it at exit, and the threads end with the process anyway.
  static ThreadPool* pool = new ThreadPool(width_for(std::getenv("FGMCAL_THREADS"), available_cpus()) - 1);
  return *pool;
}

void ThreadPool::run_job(Job& job) {
  std::unique_lock<std::mutex> l(mu_);
  (tail_ ? tail_->queued : head_) = &job;
  tail_ = &job;
  work_.notify_all();
  work_on(job, l);
  // The last pieces may still run on the pool's threads.
  done_.wait(l, [&] { return job.done == job.n; });
}

void ThreadPool::work_on(Job& job, std::unique_lock<std::mutex>& l) {
  while (job.next < job.n) {
    const size_t i = job.next++;
    if (job.next == job.n) {  // every piece handed out: off the queue
      Job** p = &head_;
      Job* prev = nullptr;
      while (*p != &job) {
        prev = *p;
        p = &(*p)->queued;
      }
      *p = job.queued;
      if (tail_ == &job) tail_ = prev;
    }
    l.unlock();
    job.fn(job.ctx, i);
    l.lock();
    // After this, under mu_, the caller may return and `job` be gone.
    if (++job.done == job.n) done_.notify_all();
  }
}

void ThreadPool::loop() {
  std::unique_lock<std::mutex> l(mu_);
  for (;;) {
    work_.wait(l, [this] { return stop_ || head_ != nullptr; });
    if (stop_) return;
    work_on(*head_, l);
  }
}

}  // namespace fgmcal
