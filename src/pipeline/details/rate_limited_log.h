// RateLimitedLog: at most one log line per key per 5 s; the rest are counted
// and reported with the next line that gets through (spdlog-style explicit
// overflow policy). Thread-safety: one owner thread per instance.
#pragma once

#include <spdlog/spdlog.h>

#include <array>
#include <chrono>
#include <memory>
#include <string>

namespace fgmcal::details {

class RateLimitedLog {
 public:
  explicit RateLimitedLog(std::shared_ptr<spdlog::logger> log) : log_(std::move(log)) {}
  void warn(size_t key, const std::string& msg) {
    const auto now = std::chrono::steady_clock::now();
    Entry& e = entries_[key % entries_.size()];
    if (e.last.time_since_epoch().count() != 0 && now - e.last < std::chrono::seconds(5)) {
      ++e.suppressed;
      return;
    }
    if (e.suppressed)
      log_->warn("{} ({} more like this suppressed)", msg, e.suppressed);
    else
      log_->warn("{}", msg);
    e.last = now;
    e.suppressed = 0;
  }

  // Keys: the Reject values (0..10), then these.
  static constexpr size_t kKeyDropNewest = 20, kKeyDropOldest = 21, kKeyPeerDisconnected = 22;  // 23: reconnect
  static constexpr size_t kKeyRevocation = 24;                                                  // 25: rebind failed
  static constexpr size_t kKeyHandshake = 26, kKeyReceiveError = 27, kKeyHarmonics = 28;

 private:
  struct Entry {
    std::chrono::steady_clock::time_point last{};
    uint64_t suppressed = 0;
  };
  std::shared_ptr<spdlog::logger> log_;
  std::array<Entry, 32> entries_{};
};

}  // namespace fgmcal::details
