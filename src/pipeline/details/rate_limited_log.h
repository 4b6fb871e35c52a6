// RateLimitedLog: at most one log line per key per 5 s; the rest are counted
// and reported with the next line that gets through (spdlog-style explicit
// overflow policy). The message is made by a callable, called only for a
// line that is written: a dropped warning builds no string (the per-frame
// path allocates nothing). Thread-safety: one owner thread per instance.
#pragma once

#include <spdlog/spdlog.h>

#include <array>
#include <chrono>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "fgmcal/check.h"
#include "fgmcal/daemon_counters.h"

namespace fgmcal::details {

class RateLimitedLog {
 public:
  // The kinds of warning, each limited on its own (one entry apiece): the
  // Reject reasons (key_of), then these. A new kind is a new enumerator.
  enum Key : size_t {
    kKeyDropNewest = kRejectReasons,
    kKeyDropOldest,
    kKeyPeerDisconnected,
    kKeyReconnectFailed,
    kKeyRevocation,
    kKeyRebindFailed,  // after a revocation
    kKeyHandshake,
    kKeyReceiveError,
    kKeyHarmonics,
    kNumKeys
  };
  // REQUIRES: r is a reason (not Reject::kAccepted).
  static constexpr Key key_of(Reject r) {
    FGMCAL_DCHECK(r != Reject::kAccepted, "RateLimitedLog::key_of: a reason");
    return static_cast<Key>(r);
  }

  explicit RateLimitedLog(std::shared_ptr<spdlog::logger> log) : log_(std::move(log)) {}

  // Logs make() as a warning unless this key logged less than 5 s ago (then
  // only counts it). make returns what spdlog formats (a std::string, a
  // const char*); it is not called for a warning that is not written.
  // REQUIRES: key < kNumKeys.
  template <typename MakeMessage>
  requires std::invocable<MakeMessage&>
  void warn(Key key, MakeMessage&& make) {
    FGMCAL_DCHECK(key < kNumKeys, "RateLimitedLog: a declared key");
    const auto now = std::chrono::steady_clock::now();
    Entry& e = entries_[key];
    if (e.last.time_since_epoch().count() != 0 && now - e.last < std::chrono::seconds(5)) {
      ++e.suppressed;
      return;
    }
    if (!log_->should_log(spdlog::level::warn)) {
      // nothing would be written: nothing is made
    } else if (e.suppressed) {
      log_->warn("{} ({} more like this suppressed)", make(), e.suppressed);
    } else {
      log_->warn("{}", make());
    }
    e.last = now;
    e.suppressed = 0;
  }

 private:
  struct Entry {
    std::chrono::steady_clock::time_point last{};
    uint64_t suppressed = 0;
  };
  std::shared_ptr<spdlog::logger> log_;
  std::array<Entry, kNumKeys> entries_{};
};

}  // namespace fgmcal::details
