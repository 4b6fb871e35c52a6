// What fgmcald's receiver and worker share, and nothing else: the ring of
// frame slots, two doorbells, and the stop/drain protocol.
//
// Stop/drain protocol:
//   1. Pipeline::request_stop() sets Receiver::stop_ (any thread).
//   2. The receiver takes what is already queued in its socket, then stores
//      input_done (release) and rings frame_ready; it publishes no slot after.
//   3. The worker, on seeing input_done (acquire) and an empty ring, exits:
//      everything accepted has been published.
// Back-pressure: the receiver, facing a full ring under the block policy,
// sleeps on space_free, which the worker rings after every pop (a syscall
// only when the receiver is actually asleep).
// drop-oldest: only the consumer may pop, so the receiver asks for it by
// incrementing drop_oldest_requests (release) and the worker discards one
// frame per request.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <vector>

#include "details/doorbell.h"
#include "details/spsc_ring.h"
#include "fgmcal/cal_math.h"

namespace fgmcal::details {

using Clock = std::chrono::steady_clock;

// One frame in flight: written by the receiver, calibrated in place by the worker.
struct FrameSlot {
  uint8_t probe = 0;
  uint64_t sequence = 0;
  double start_time = 0.0;
  double sun_pulse_time = 0.0;
  Clock::time_point received{};
  bool sequence_reset = false;  // the source restarted: the worker restarts the probe's DAC series
  SampleParams params;
  size_t n = 0;
  std::vector<int32_t> b1, b2, b3;  // capacity max_samples, reserved at start-up
};

struct Handoff {
  Handoff(size_t slots, size_t max_samples)
      : ring(slots, [max_samples](FrameSlot& s) {
          s.b1.resize(max_samples);
          s.b2.resize(max_samples);
          s.b3.resize(max_samples);
        }) {}

  SpscRing<FrameSlot> ring;
  Doorbell frame_ready;  // receiver -> worker: a slot was published, or input_done
  Doorbell space_free;   // worker -> receiver: a slot was popped
  std::atomic<bool> input_done{false};
  std::atomic<uint64_t> drop_oldest_requests{0};
};

}  // namespace fgmcal::details
