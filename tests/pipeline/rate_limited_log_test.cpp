#include "details/rate_limited_log.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>

#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

namespace fgmcal::details {
namespace {

class RateLimitedLogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto sink = std::make_shared<spdlog::sinks::ostream_sink_st>(out_);
    sink->set_pattern("%v");
    log_ = std::make_shared<spdlog::logger>("rate_limited_log_test", sink);
  }
  size_t lines() const {
    const std::string s = out_.str();
    return static_cast<size_t>(std::count(s.begin(), s.end(), '\n'));
  }
  std::ostringstream out_;
  std::shared_ptr<spdlog::logger> log_;
};

TEST_F(RateLimitedLogTest, EveryKeyIsLimitedOnItsOwn) {
  // Each reason and each declared kind logs its first warning: no two share
  // an entry (the receiver and worker once made keys as "another key + 1").
  using L = RateLimitedLog;
  std::vector<L::Key> keys;
  for (size_t r = 0; r < kRejectReasons; ++r) keys.push_back(L::key_of(static_cast<Reject>(r)));
  for (L::Key k : {L::kKeyDropNewest, L::kKeyDropOldest, L::kKeyPeerDisconnected, L::kKeyReconnectFailed,
                   L::kKeyRevocation, L::kKeyRebindFailed, L::kKeyHandshake, L::kKeyReceiveError, L::kKeyHarmonics})
    keys.push_back(k);
  EXPECT_EQ(keys.size(), static_cast<size_t>(L::kNumKeys));  // a kind added is a kind listed here
  RateLimitedLog limited(log_);
  int made = 0;
  for (size_t i = 0; i < keys.size(); ++i) {
    limited.warn(keys[i], [&] {
      ++made;
      return "kind " + std::to_string(i);
    });
  }
  EXPECT_EQ(made, static_cast<int>(keys.size()));
  EXPECT_EQ(lines(), keys.size());
  for (size_t i = 0; i < keys.size(); ++i)
    EXPECT_NE(out_.str().find("kind " + std::to_string(i) + "\n"), std::string::npos) << i;
}

TEST_F(RateLimitedLogTest, ADroppedWarningIsCountedAndItsMessageNeverMade) {
  RateLimitedLog limited(log_);
  int made = 0;
  const auto make = [&] {
    ++made;
    return std::string("ring full: dropping newest frames (ring.policy = drop-newest)");
  };
  for (int i = 0; i < 100; ++i) limited.warn(RateLimitedLog::kKeyDropNewest, make);
  EXPECT_EQ(made, 1);
  EXPECT_EQ(out_.str(), "ring full: dropping newest frames (ring.policy = drop-newest)\n");
  // Another kind is not held back by the first.
  limited.warn(RateLimitedLog::kKeyDropOldest, [] { return "ring full: dropping oldest"; });
  EXPECT_EQ(lines(), 2u);
}

TEST_F(RateLimitedLogTest, NothingIsMadeWhenTheLoggerWouldNotWriteAWarning) {
  log_->set_level(spdlog::level::err);
  RateLimitedLog limited(log_);
  int made = 0;
  limited.warn(RateLimitedLog::key_of(Reject::kMalformed), [&] {
    ++made;
    return std::string("input rejected (malformed)");
  });
  EXPECT_EQ(made, 0);
  EXPECT_EQ(out_.str(), "");
}

}  // namespace
}  // namespace fgmcal::details
