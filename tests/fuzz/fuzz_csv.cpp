// libFuzzer: the CSV sample reader (header + rows).
#include <cstdint>
#include <memory>
#include <sstream>
#include <vector>

#include "fgmcal/csv_samples.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto in = std::make_unique<std::istringstream>(std::string(reinterpret_cast<const char*>(data), size));
  auto r = fgmcal::CsvSampleReader::from_stream(std::move(in), "fuzz.csv", fgmcal::CsvDefaults{4.0});
  if (!r.is_ok()) return 0;
  std::vector<fgmcal::CsvSample> rows;
  while (true) {
    rows.clear();
    auto n = r.value()->read(rows, 64);
    if (!n.is_ok() || n.value() == 0) break;
    for (const auto& s : rows) {
      if (!(s.params.rate_hz > 0)) __builtin_trap();  // the reader guarantees a usable rate
    }
  }
  return 0;
}
