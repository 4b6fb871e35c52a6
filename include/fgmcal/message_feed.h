// MessageFeed: a thread that receives from a subscriber into pending
// batches, handed to a consumer at least every 200 ms or every 512 messages,
// so a slow consumer (a database commit) never stalls the socket. Messages
// whose topic starts with `side_prefix` go to the side batch (fgm-archive:
// spin fits, "fgs/", are another message than frames).
// Thread-safety: take(), received() and join() from one consumer thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "fgmcal/curve_client.h"

namespace fgmcal::transport {

struct MessageBatch {
  std::vector<zmq::message_t> main, side;
  bool empty() const { return main.empty() && side.empty(); }
};

class MessageFeed {
 public:
  using LogFn = std::function<void(const std::string&)>;
  // Starts receiving from `sub` until `stop` is set (an allocation failure
  // also sets it, logged). REQUIRES: sub and stop outlive the feed.
  MessageFeed(ReconnectingSubscriber& sub, std::atomic<bool>& stop, std::string side_prefix, LogFn log);
  ~MessageFeed() { join(); }
  // After the input ended: the thread is done, received() final.
  void join() {
    if (thread_.joinable()) thread_.join();
  }
  // Waits up to 200 ms for 512 messages or the end of input; swaps what came
  // into `batch`. Returns false once the input has ended (the batch holds the rest).
  bool take(MessageBatch& batch);
  uint64_t received() const { return received_.load(std::memory_order_relaxed); }

 private:
  void run();
  ReconnectingSubscriber& sub_;
  std::atomic<bool>& stop_;
  const std::string side_prefix_;
  LogFn log_;
  std::atomic<uint64_t> received_{0};
  std::mutex mu_;
  std::condition_variable cv_;
  MessageBatch pending_;     // guarded by mu_
  bool input_done_ = false;  // guarded by mu_
  std::thread thread_;       // last: started once the members above exist
};

}  // namespace fgmcal::transport
