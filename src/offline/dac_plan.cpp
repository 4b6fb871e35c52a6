// The offline DAC correction's first pass (DacPlan): the corrections of each
// series, run-length encoded, taken back in input order by calibrate_csv.
#include <vector>

#include "fgmcal/csv_apply.h"

namespace fgmcal {
namespace {
constexpr size_t kBatch = 4096;
}  // namespace

void DacPlan::Track::append(int32_t v) {
  if (!runs.empty() && runs.back().value == v)
    ++runs.back().count;
  else
    runs.push_back(Run{1, v});
}

int32_t DacPlan::next(DataType type, size_t c) {
  Track& t = tracks_[static_cast<size_t>(type)][c];
  while (t.at < t.runs.size() && t.used >= t.runs[t.at].count) {
    ++t.at;
    t.used = 0;
  }
  if (t.at >= t.runs.size()) return 0;  // cannot happen: pass 2 reads what pass 1 read
  ++t.used;
  return t.runs[t.at].value;
}

Result<DacPlan> DacPlan::build(CsvSampleReader& in, const DacTable& table, size_t probe) {
  DacPlan plan;
  std::array<std::array<DacSeries, 3>, 3> series{};
  for (size_t t = 0; t < 3; ++t)
    for (size_t c = 0; c < 3; ++c) series[t][c].configure(static_cast<DataType>(t), table.at(probe, c));
  std::vector<CsvSample> rows;
  rows.reserve(kBatch);
  while (true) {
    rows.clear();
    auto got = in.read(rows, kBatch);
    if (!got.is_ok()) return got.status();
    if (got.value() == 0) break;
    for (const CsvSample& r : rows) {
      if (r.missing) continue;  // not a sample of the series (calibrate_csv skips it too)
      const size_t t = static_cast<size_t>(r.params.type);
      for (size_t c = 0; c < 3; ++c) {
        DacSeries& s = series[t][c];
        const bool had = s.samples() > 0;
        const int32_t fin = s.push(r.b[c], r.params.rate_hz);
        if (had) plan.tracks_[t][c].append(fin);
      }
    }
  }
  for (size_t t = 0; t < 3; ++t)
    for (size_t c = 0; c < 3; ++c) {
      if (series[t][c].samples() > 0) plan.tracks_[t][c].append(0);  // the series' last sample
      plan.jumps_ += series[t][c].jumps();
    }
  return plan;
}

}  // namespace fgmcal
