#include "fgmcal/message_feed.h"

#include <cstring>

namespace fgmcal::transport {

MessageFeed::MessageFeed(ReconnectingSubscriber& sub, std::atomic<bool>& stop, std::string side_prefix, LogFn log)
    : sub_(sub), stop_(stop), side_prefix_(std::move(side_prefix)), log_(std::move(log)), thread_([this] { run(); }) {}

bool MessageFeed::take(MessageBatch& batch) {
  std::unique_lock lk(mu_);
  cv_.wait_for(lk, std::chrono::milliseconds(200), [&] { return input_done_ || pending_.main.size() >= 512; });
  batch.main.swap(pending_.main);
  batch.side.swap(pending_.side);
  return !input_done_;
}

void MessageFeed::run() {
  try {
    zmq::message_t topic, payload;
    bool has_topic = false;
    while (!stop_.load()) {
      if (sub_.recv(topic, payload, &has_topic, 100) != RecvStatus::kMessage) continue;
      received_.fetch_add(1, std::memory_order_relaxed);
      const bool side = has_topic && topic.size() >= side_prefix_.size() &&
                        std::memcmp(topic.data(), side_prefix_.data(), side_prefix_.size()) == 0;
      std::lock_guard lk(mu_);
      (side ? pending_.side : pending_.main).push_back(std::move(payload));
      payload = zmq::message_t();
      if (pending_.main.size() >= 512) cv_.notify_one();
    }
  } catch (const std::exception& e) {  // bad_alloc: stop as if asked, what came is handed over
    if (log_) log_(std::string(e.what()) + "; stopping");
    stop_.store(true);
  }
  std::lock_guard lk(mu_);
  input_done_ = true;
  cv_.notify_one();
}

}  // namespace fgmcal::transport
