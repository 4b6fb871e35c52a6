// libFuzzer target: the CDF reader (structure and every variable's values)
// and the L1 FGM layout over it must turn any byte string into a value or
// an error, never a crash, a hang or an unbounded allocation.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fgmcal/cdf.h"
#include "fgmcal/l1_fgm.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto f = fgmcal::cdf::CdfFile::parse(std::vector<uint8_t>(data, data + size), "fuzz.cdf");
  if (!f.is_ok()) return 0;
  for (const fgmcal::cdf::Variable& v : f.value().variables()) {
    auto r = f.value().read(v);
    if (r.is_ok() && r.value().elements() > 0) (void)r.value().as_double(r.value().elements() - 1);
  }
  (void)f.value().global_text("Project");
  auto l1 = fgmcal::read_l1_fgm(f.value(), "tha", std::nullopt);
  return 0;
}
