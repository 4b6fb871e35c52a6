// The ring's REQUIRES clauses are checked. This file turns FGMCAL_DCHECK on
// whatever the build type, and instantiates the ring only for its own type
// (so no other translation unit shares the instantiation).
#ifndef FGMCAL_DCHECKS
#define FGMCAL_DCHECKS 1
#endif
#include <gtest/gtest.h>

#include "details/spsc_ring.h"

namespace fgmcal {
namespace {

struct ContractItem {
  int v = 0;
};

TEST(SpscRingContract, PublishWithoutAGrantedSlotIsCaught) {
  EXPECT_DEATH(
      {
        SpscRing<ContractItem> r(2);
        r.publish();
      },
      "publish\\(\\) without a slot");
}

TEST(SpscRingContract, PopWithoutAGrantedSlotIsCaught) {
  EXPECT_DEATH(
      {
        SpscRing<ContractItem> r(2);
        r.pop();
      },
      "pop\\(\\) without a slot");
}

TEST(SpscRingContract, ACapacityOfZeroIsCaught) {
  EXPECT_DEATH({ SpscRing<ContractItem> r(0); }, "capacity 0");
}

TEST(SpscRingContract, TheGrantedPathPasses) {
  SpscRing<ContractItem> r(1);
  ContractItem* w = r.write_slot();
  ASSERT_NE(w, nullptr);
  w->v = 7;
  r.publish();
  EXPECT_EQ(r.write_slot(), nullptr);  // full: nothing granted, publish would be caught
  ContractItem* f = r.front();
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->v, 7);
  r.pop();
  EXPECT_EQ(r.front(), nullptr);
}

}  // namespace
}  // namespace fgmcal
