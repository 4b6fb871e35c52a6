// ThreadPool: the process's long-lived helper threads, for splitting a loop
// over a block into independent pieces (the CSV reader's parse, the
// calibrated CSV's and HAPI CSV's formatting, the spin tone's chunk fits and
// slices) so that `fgmcal apply`, `fgmcal l2` and fgm-archive use the
// machine's cores. No thread is started per call or per request: the threads
// of `shared()` start at its first use and live until the process exits
// (leveldb's Env::Default() schedules on its background thread the same way).
//
// parallel_for(n, fn) runs fn(0) .. fn(n - 1), each exactly once, on the
// pool's threads and on the caller, and returns when every one has returned;
// the caller may then read what they wrote. The caller takes pieces itself,
// so a call finishes even when every pool thread is busy with other callers'
// pieces (they then only run late, never block it), and a pool of no threads
// runs everything on the caller. Which thread runs a piece is not fixed:
// results must not depend on it (each piece writes its own slot). fn must
// not throw (the callers return Status values). A piece costs at most one
// cross-core wake-up (~20 us here), so pieces should take milliseconds.
//
// Thread-safety: any number of threads may call parallel_for and run at once.
// Allocation: none per call.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace fgmcal {

class ThreadPool {
 public:
  // `threads` helper threads (fewer when the system refuses one).
  explicit ThreadPool(unsigned threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  // The process's pool: width_for(getenv("FGMCAL_THREADS"), the CPUs this
  // process may run on) - 1 threads, started at the first call.
  static ThreadPool& shared();
  // Pieces at once for a process allowed `cpus` CPUs (its affinity mask, which
  // Slurm and taskset set, not the machine's count): FGMCAL_THREADS when it is
  // an integer 1..64 (`fgmcal l2 --tree -j N` gives each day's process its
  // share), else min(cpus, 4); at least 1.
  static unsigned width_for(const char* env, unsigned cpus);
  // The CPUs of this process's affinity mask (the machine's count if unknown).
  static unsigned available_cpus();
  // Pieces that can run at once: the helper threads and the caller.
  unsigned width() const { return static_cast<unsigned>(threads_.size()) + 1; }

  template <typename Fn>
  void parallel_for(size_t n, const Fn& fn) {
    if (n == 0) return;
    if (n == 1 || threads_.empty()) {
      for (size_t i = 0; i < n; ++i) fn(i);
      return;
    }
    // A plain function pointer and context: std::function could allocate.
    Job job;
    job.fn = &call<Fn>;
    job.ctx = &fn;
    job.n = n;
    run_job(job);
  }
  // a and b at once (a on the caller unless the pool's thread is quicker).
  template <typename A, typename B>
  void run(A&& a, B&& b) {
    parallel_for(2, [&](size_t i) { i == 0 ? a() : b(); });
  }

 private:
  struct Job {
    void (*fn)(const void*, size_t) = nullptr;
    const void* ctx = nullptr;
    size_t n = 0;
    // Guarded by mu_:
    size_t next = 0;        // the next piece to hand out
    size_t done = 0;        // pieces finished
    Job* queued = nullptr;  // the next job in the queue
  };
  template <typename Fn>
  static void call(const void* f, size_t i) {
    (*static_cast<const Fn*>(f))(i);
  }
  void run_job(Job& job);
  void loop();
  // Runs pieces of `job` while it has some; returns with mu_ held. REQUIRES: `l` holds mu_.
  void work_on(Job& job, std::unique_lock<std::mutex>& l);

  std::mutex mu_;
  std::condition_variable work_;  // a job queued, or stop
  std::condition_variable done_;  // a job's last piece finished
  // Guarded by mu_:
  Job* head_ = nullptr;  // jobs with pieces not yet handed out, oldest first
  Job* tail_ = nullptr;
  bool stop_ = false;

  std::vector<std::thread> threads_;  // last: started once the members above exist
};

}  // namespace fgmcal
