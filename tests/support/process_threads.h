// The threads of this process now (/proc/self/task), counted apart from any
// pool's own bookkeeping: what a test of "no thread started per call" reads.
#pragma once

#include <dirent.h>

namespace fgmcal::test_support {

inline int process_threads() {
  int n = 0;
  DIR* d = opendir("/proc/self/task");
  if (!d) return -1;
  while (dirent* e = readdir(d))
    if (e->d_name[0] != '.') ++n;
  closedir(d);
  return n;
}

}  // namespace fgmcal::test_support
