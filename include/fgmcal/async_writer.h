// AsyncWriter: buffers written by a thread of their own, so the kernel's
// copy of one buffer overlaps the making of the next (`fgmcal apply`'s
// calibrated CSV into its FILE: a quarter of its time; HAPI binary into its
// socket: half). Up to `depth` writes are queued (one by default): write()
// waits while that many are not yet written, so with depth + 1 buffers in
// turn the caller always fills one the writer no longer reads.
//
// The thread is a WriterLane's. A writer made with only a depth has a lane of
// its own (one thread for its life: `fgmcal apply`'s one output); one made on
// a lane from WriterLanes borrows a long-lived thread and gives it back when
// destroyed (a server's requests: no thread started per request).
// Thread-safety: write() and finish() from one thread; the sink is called
// from the lane's thread only, one call at a time. WriterLanes is thread-safe.
#pragma once

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "fgmcal/status.h"

namespace fgmcal {

// A writer thread and its queue, used by one AsyncWriter at a time.
class WriterLane {
 public:
  using Sink = std::function<std::string(const char* p, size_t n)>;
  // REQUIRES: depth >= 1.
  explicit WriterLane(size_t depth);
  ~WriterLane();
  WriterLane(const WriterLane&) = delete;
  WriterLane& operator=(const WriterLane&) = delete;

  size_t depth() const { return queue_.size(); }

 private:
  friend class AsyncWriter;
  struct Pieces {
    const char* p[2] = {nullptr, nullptr};
    size_t n[2] = {0, 0};
  };
  // REQUIRES: nothing queued (the previous user finished).
  void begin(Sink sink);
  Status write(const char* a, size_t na, const char* b, size_t nb);
  Status finish();
  void loop();

  std::mutex mu_;
  std::condition_variable cv_;
  // Guarded by mu_:
  Sink sink_;                  // the current user's; called with mu_ released (set only while idle)
  std::vector<Pieces> queue_;  // a ring of `depth` slots
  size_t head_ = 0;            // the oldest queued write (being written while queued_ > 0)
  size_t queued_ = 0;
  bool stop_ = false;
  std::string error_;  // the current user's first failed write's reason

  std::thread thread_;  // last: started once the members above exist
};

// Lanes of one depth, made when none is free and kept for reuse: as many
// threads as writers ever ran at once.
class WriterLanes {
 public:
  // REQUIRES: depth >= 1.
  explicit WriterLanes(size_t depth) : depth_(depth) {}
  WriterLanes(const WriterLanes&) = delete;
  WriterLanes& operator=(const WriterLanes&) = delete;

  // Returned to the free list when the pointer is destroyed.
  // REQUIRES: the WriterLanes outlives what it returns.
  struct Return {
    WriterLanes* owner;
    void operator()(WriterLane* lane) const;
  };
  using Lease = std::unique_ptr<WriterLane, Return>;
  Lease acquire();

  size_t size() const;  // lanes made so far

 private:
  const size_t depth_;
  mutable std::mutex mu_;
  std::vector<std::unique_ptr<WriterLane>> all_;  // guarded by mu_
  std::vector<WriterLane*> free_;                 // guarded by mu_
};

class AsyncWriter {
 public:
  // Writes all of [p, p + n) or returns why not ("" when written).
  using Sink = WriterLane::Sink;
  // A lane of its own, `depth` deep. REQUIRES: depth >= 1.
  explicit AsyncWriter(Sink sink, size_t depth = 1);
  // On a borrowed lane (its depth), given back when this is destroyed.
  AsyncWriter(Sink sink, WriterLanes::Lease lane);
  ~AsyncWriter();
  AsyncWriter(const AsyncWriter&) = delete;
  AsyncWriter& operator=(const AsyncWriter&) = delete;

  // Waits until fewer than `depth` writes are queued, then queues [a, a + na)
  // and [b, b + nb), written in that order after every earlier write.
  // REQUIRES: both stay unchanged until `depth` more write()s or finish()
  // have returned. Returns the first write error so far ("output: write
  // failed: <reason>"); after one, nothing more is written.
  Status write(const char* a, size_t na, const char* b, size_t nb) { return lane_->write(a, na, b, nb); }
  // Waits until every queued write is done; returns the first error of any write.
  Status finish() { return lane_->finish(); }

 private:
  std::unique_ptr<WriterLane> own_;  // null on a borrowed lane
  WriterLanes::Lease borrowed_;      // null on an own lane
  WriterLane* lane_;
};

}  // namespace fgmcal
