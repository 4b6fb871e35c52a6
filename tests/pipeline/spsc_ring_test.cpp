#include "details/spsc_ring.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <thread>
#include <vector>

namespace fgmcal {
namespace {

TEST(SpscRing, FullAndEmptyAreValues) {
  SpscRing<int> r(2);
  EXPECT_EQ(r.capacity(), 2u);
  EXPECT_EQ(r.front(), nullptr);
  *r.write_slot() = 1;
  r.publish();
  *r.write_slot() = 2;
  r.publish();
  EXPECT_EQ(r.write_slot(), nullptr);  // full
  EXPECT_EQ(r.size_approx(), 2u);
  EXPECT_EQ(*r.front(), 1);
  r.pop();
  ASSERT_NE(r.write_slot(), nullptr);
  *r.write_slot() = 3;
  r.publish();
  EXPECT_EQ(*r.front(), 2);
  r.pop();
  EXPECT_EQ(*r.front(), 3);
  r.pop();
  EXPECT_EQ(r.front(), nullptr);
  EXPECT_EQ(r.size_approx(), 0u);
}

TEST(SpscRing, InitRunsOncePerSlotAndSlotsAreReused) {
  int inits = 0;
  SpscRing<std::vector<int>> r(3, [&](std::vector<int>& v) {
    v.reserve(100);
    ++inits;
  });
  EXPECT_EQ(inits, 4);
  for (int i = 0; i < 10; ++i) {
    std::vector<int>* s = r.write_slot();
    ASSERT_NE(s, nullptr);
    EXPECT_GE(s->capacity(), 100u);
    s->assign(50, i);
    r.publish();
    EXPECT_EQ(r.front()->at(0), i);
    r.pop();
  }
}

// Every item exactly once, in order, across threads, with payload integrity
// (a torn slot would show a mismatched checksum). Bounded: 2M items.
TEST(SpscRing, ThreadedStressEveryItemOnceInOrder) {
  struct Item {
    uint64_t seq;
    uint64_t payload[6];
  };
  constexpr uint64_t kItems = 2'000'000;
  SpscRing<Item> r(64);
  std::thread producer([&] {
    for (uint64_t i = 0; i < kItems;) {
      Item* s = r.write_slot();
      if (!s) {
        std::this_thread::yield();
        continue;
      }
      s->seq = i;
      for (int k = 0; k < 6; ++k) s->payload[k] = i * 31 + static_cast<uint64_t>(k);
      r.publish();
      ++i;
    }
  });
  uint64_t expect = 0, bad = 0;
  while (expect < kItems) {
    Item* s = r.front();
    if (!s) {
      std::this_thread::yield();
      continue;
    }
    if (s->seq != expect) ++bad;
    for (int k = 0; k < 6; ++k) bad += s->payload[k] != s->seq * 31 + static_cast<uint64_t>(k);
    r.pop();
    ++expect;
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(expect, kItems);
  EXPECT_EQ(r.front(), nullptr);
}

}  // namespace
}  // namespace fgmcal
