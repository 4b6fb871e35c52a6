// libFuzzer: the cal-file parser; what parses must write and parse back.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "fgmcal/cal_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto r = fgmcal::CalFile::parse(text, "fuzz");
  if (!r.is_ok()) {
    if (r.status().message().rfind("fuzz", 0) != 0) std::abort();  // every error names the file
    return 0;
  }
  const fgmcal::CalFile& f = r.value();
  (void)f.select(0.0);
  (void)f.select(f[f.size() - 1].time + 1.0);
  for (size_t i = 0; i < f.size(); ++i) (void)f.bz_correction(i, f[i].time + 10.0);
  auto back = fgmcal::CalFile::parse(f.to_text(), "back");
  // Times are written to 1 ms, so records closer than that may collapse; anything else must round-trip.
  if (!back.is_ok() && back.status().message().find("not strictly increasing") == std::string::npos) std::abort();
  if (back.is_ok() && back.value().size() != f.size()) std::abort();
  return 0;
}
