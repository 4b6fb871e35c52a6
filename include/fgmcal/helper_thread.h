// HelperThread: one extra thread for splitting a loop over a block in two
// halves (the CSV reader's parse, the calibrated CSV's formatting), so that
// `fgmcal apply` uses both cores of a 2-core machine.
//
// run(a, b) runs b on the helper while the calling thread runs a, and returns
// when both have returned: the caller may then read what b wrote. a and b
// must not throw (the callers return Status values). On a machine with one
// CPU, or when the thread could not be started, b runs after a on the caller.
// The helper blocks on a condition variable between calls (no spinning); a
// call costs one cross-core wake-up (~20 us here), so blocks should take
// milliseconds (thousands of rows).
//
// Thread-safety: run() is called from one thread at a time. Allocation: none
// per call.
#pragma once

#include <condition_variable>
#include <mutex>
#include <system_error>
#include <thread>
#include <utility>

namespace fgmcal {

class HelperThread {
 public:
  HelperThread();
  ~HelperThread();
  HelperThread(const HelperThread&) = delete;
  HelperThread& operator=(const HelperThread&) = delete;

  template <typename A, typename B>
  void run(A&& a, B&& b) {
    if (!thread_.joinable()) {
      a();
      b();
      return;
    }
    // A plain function pointer and context: std::function could allocate for
    // a lambda capturing more than two pointers.
    post(&call<std::remove_reference_t<B>>, &b);
    a();
    wait();
  }

 private:
  template <typename F>
  static void call(void* f) {
    (*static_cast<F*>(f))();
  }
  void post(void (*fn)(void*), void* ctx);
  void wait();
  void loop();

  std::mutex mu_;
  std::condition_variable cv_;
  // Guarded by mu_:
  void (*fn_)(void*) = nullptr;
  void* ctx_ = nullptr;
  bool busy_ = false;  // a job posted and not yet finished
  bool stop_ = false;

  std::thread thread_;  // last: started once the members above exist
};

}  // namespace fgmcal
