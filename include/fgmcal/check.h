// FGMCAL_DCHECK(cond, why): a REQUIRES clause of a contract, checked where
// FGMCAL_DCHECKS is defined (fgmcal::options defines it for the Debug build
// type and every sanitizer build; a test may define it before its includes)
// and compiled out of release builds, whose hot path does not pay a branch per
// call for the caller's side of a contract. A failed check names the file,
// line, condition and clause on stderr and aborts: a broken contract is a bug,
// not an input error, and continuing would corrupt state silently.
#pragma once

#include <cstdio>
#include <cstdlib>

namespace fgmcal::details {

[[noreturn]] inline void dcheck_failed(const char* file, int line, const char* cond, const char* why) noexcept {
  std::fprintf(stderr, "%s:%d: FGMCAL_DCHECK(%s) failed: %s\n", file, line, cond, why);
  std::abort();
}

}  // namespace fgmcal::details

#if defined(FGMCAL_DCHECKS)
#define FGMCAL_DCHECK(cond, why) \
  ((cond) ? static_cast<void>(0) : ::fgmcal::details::dcheck_failed(__FILE__, __LINE__, #cond, why))
#else
// Not evaluated, but still compiled: a check cannot rot in release builds.
#define FGMCAL_DCHECK(cond, why) static_cast<void>(sizeof(static_cast<bool>(cond)))
#endif
