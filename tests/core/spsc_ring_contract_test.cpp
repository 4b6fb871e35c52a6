// The ring's REQUIRES clauses are asserted. This file is compiled with
// assertions on whatever the build type, and instantiates the ring only for
// its own type (so no other translation unit shares the instantiation).
#undef NDEBUG
#include <gtest/gtest.h>

#include "fgmcal/spsc_ring.h"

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
