// A counting global operator new for tests that prove "no allocation per
// batch/frame". Linked into a test binary, it counts every allocation.
#pragma once

namespace fgmcal::test {
// Number of operator new calls so far in this process (all threads).
long allocation_count();
}  // namespace fgmcal::test
