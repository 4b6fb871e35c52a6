// Liveness: a worker whose heartbeat stands still for 2 s is not alive; one
// that beats is, however long it has been idle; /healthz (healthy) also asks
// for fresh input when input.max_silence_s is set. Real time (2.2 s sleeps).
#include "fgmcal/liveness.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace fgmcal {
namespace {

using std::chrono::milliseconds;

uint64_t now_ns() {
  return static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
}

TEST(Liveness, AStillHeartbeatIsAWedgedWorkerAfter2sAndABeatRevivesIt) {
  DaemonCounters c;
  c.started_ns.store(now_ns());
  Liveness l(c, 0.0);
  std::string why;
  EXPECT_TRUE(l.worker_alive(&why));
  std::this_thread::sleep_for(milliseconds(2200));
  EXPECT_FALSE(l.worker_alive(&why));
  EXPECT_EQ(why, "worker thread has not advanced for 2 s");
  EXPECT_FALSE(l.healthy(nullptr));
  c.worker_heartbeat.fetch_add(1);
  EXPECT_TRUE(l.worker_alive(nullptr));
  EXPECT_TRUE(l.healthy(nullptr));  // no max_silence_s: input freshness not asked
}

TEST(Liveness, ABeatingWorkerStaysAliveAndSilentInputFailsOnlyHealthz) {
  DaemonCounters c;
  c.started_ns.store(now_ns());
  Liveness l(c, 1.0);             // input.max_silence_s = 1
  for (int i = 0; i < 11; ++i) {  // 2.2 s of an idle worker beating every 200 ms
    c.worker_heartbeat.fetch_add(1);
    EXPECT_TRUE(l.worker_alive(nullptr)) << i;
    std::this_thread::sleep_for(milliseconds(200));
  }
  std::string why;
  EXPECT_FALSE(l.healthy(&why));  // no input for 2.2 s > 1 s
  EXPECT_NE(why.find("no input for 2 s"), std::string::npos) << why;
  c.last_input_ns.store(now_ns());
  c.worker_heartbeat.fetch_add(1);
  EXPECT_TRUE(l.healthy(nullptr));
}

}  // namespace
}  // namespace fgmcal
