// DacStream (csv_apply.h) against the per-sample definition: each sample's
// correction is what DacSeries::push returns when the next sample of its
// series is pushed, 0 for a series' last sample.
#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <vector>

#include "fgmcal/csv_apply.h"

namespace fgmcal {
namespace {

std::vector<DacCorrection> by_push(const std::vector<CsvSample>& rows, const DacTable& table, size_t probe) {
  std::array<std::array<DacSeries, 3>, 3> s{};
  for (size_t t = 0; t < 3; ++t)
    for (size_t c = 0; c < 3; ++c) s[t][c].configure(static_cast<DataType>(t), table.at(probe, c));
  std::vector<DacCorrection> out(rows.size());
  std::array<long, 3> prev = {-1, -1, -1};
  for (size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].missing) continue;
    const auto t = static_cast<size_t>(rows[i].params.type);
    for (size_t c = 0; c < 3; ++c) {
      const int32_t fin = s[t][c].push(rows[i].b[c], rows[i].params.rate_hz);
      if (prev[t] >= 0) out[static_cast<size_t>(prev[t])][c] = fin;
    }
    prev[t] = static_cast<long>(i);
  }
  return out;
}

// Rows about the thresholds (every type, runs of random length, missing
// rows, counts at the int32 limits), fed in random pieces and dropped as
// they become final, as calibrate_csv does.
TEST(DacStream, PiecewiseFeedingEqualsPushingEverySample) {
  const DacTable& table = DacTable::builtin();
  std::mt19937 g(7);
  std::vector<CsvSample> rows;
  const DataType types[] = {DataType::kFgl, DataType::kFgh, DataType::kFge};
  const double rates[] = {16.0, 128.0, 8.0};
  while (rows.size() < 60000) {
    const size_t t = g() % 3, len = 1 + g() % 700;
    for (size_t k = 0; k < len; ++k) {
      CsvSample r;
      r.params.type = types[t];
      r.params.rate_hz = rates[t];
      for (size_t c = 0; c < 3; ++c) {
        const double T = table.at(0, c).threshold, J = table.at(0, c).jump;
        r.b[c] = static_cast<int32_t>(T + (static_cast<double>(g() % 3000) / 1000.0 - 1.5) * J +
                                      (g() % 10 < 3 ? J : 0));
      }
      if (g() % 500 == 0) r.b[g() % 3] = std::numeric_limits<int32_t>::max();
      if (g() % 500 == 0) r.b[g() % 3] = std::numeric_limits<int32_t>::min();
      r.missing = g() % 300 == 0;
      rows.push_back(r);
    }
  }
  const std::vector<DacCorrection> want = by_push(rows, table, 0);
  DacStream stream(table, 0);
  std::vector<CsvSample> held;
  std::vector<DacCorrection> corr;
  std::vector<DacCorrection> got;
  size_t at = 0;
  while (at < rows.size()) {
    const size_t n = std::min<size_t>(1 + g() % 5000, rows.size() - at);
    const size_t before = held.size();
    held.insert(held.end(), rows.begin() + static_cast<long>(at), rows.begin() + static_cast<long>(at + n));
    at += n;
    corr.resize(held.size());
    const size_t ready = stream.feed(held, before, corr);
    ASSERT_LE(ready, held.size());
    got.insert(got.end(), corr.begin(), corr.begin() + static_cast<long>(ready));
    held.erase(held.begin(), held.begin() + static_cast<long>(ready));
    corr.erase(corr.begin(), corr.begin() + static_cast<long>(ready));
    stream.drop(ready);
  }
  stream.finish();
  got.insert(got.end(), corr.begin(), corr.end());
  ASSERT_EQ(got.size(), rows.size());
  size_t nonzero = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    for (size_t c = 0; c < 3; ++c) ASSERT_EQ(got[i][c], want[i][c]) << "row " << i << " component " << c;
    nonzero += want[i][0] != 0;
  }
  EXPECT_GT(nonzero, 1000u);  // the rows exercise the correction
}

}  // namespace
}  // namespace fgmcal
