// The offline DAC correction in one pass (DacStream, csv_apply.h).
#include <limits>
#include <vector>

#include "fgmcal/csv_apply.h"

namespace fgmcal {
namespace {
constexpr size_t kNone = std::numeric_limits<size_t>::max();
}  // namespace

DacStream::DacStream(const DacTable& table, size_t probe) {
  for (size_t t = 0; t < 3; ++t)
    for (size_t c = 0; c < 3; ++c) series_[t][c].configure(static_cast<DataType>(t), table.at(probe, c));
  pending_.fill(kNone);
}

size_t DacStream::ready(size_t held) const {
  size_t r = held;
  for (size_t p : pending_) r = p < r ? p : r;
  return r;
}

size_t DacStream::feed(std::span<const CsvSample> rows, size_t from, std::span<DacCorrection> corr) {
  for (size_t i = from; i < rows.size(); ++i) {
    const CsvSample& r = rows[i];
    corr[i] = DacCorrection{};
    if (r.missing) continue;  // not a sample of the series (calibrate_csv skips it too)
    const size_t t = static_cast<size_t>(r.params.type);
    for (size_t c = 0; c < 3; ++c) {
      const int32_t fin = series_[t][c].push(r.b[c], r.params.rate_hz);
      // The previous sample's final correction; none is pending when it was
      // the first of its series or was settled by a look ahead (settle()),
      // which gave this same value.
      if (pending_[t] != kNone) corr[pending_[t]][c] = fin;
    }
    pending_[t] = i;
  }
  return ready(rows.size());
}

Status DacStream::settle(std::span<const CsvSample> rows, std::span<DacCorrection> corr, CsvSampleReader& in) {
  // The series holding the earliest undecided row back: its next sample, read
  // ahead without consuming it, decides that row's correction.
  size_t t = 0;
  for (size_t k = 1; k < 3; ++k)
    if (pending_[k] < pending_[t]) t = k;
  if (pending_[t] == kNone || pending_[t] >= rows.size()) return Status::ok();
  CsvSample next;
  auto found = in.find_ahead(static_cast<DataType>(t), &next);
  if (!found.is_ok()) return found.status();
  for (size_t c = 0; c < 3; ++c) {
    DacSeries copy = series_[t][c];  // a value: the real series takes the sample when it is read
    corr[pending_[t]][c] = found.value() ? copy.push(next.b[c], next.params.rate_hz) : 0;
  }
  pending_[t] = kNone;
  ++settled_;
  return Status::ok();
}

void DacStream::finish() {
  // The last sample of each series keeps 0, as in the mission's loop.
  pending_.fill(kNone);
}

void DacStream::drop(size_t k) {
  for (size_t& p : pending_)
    if (p != kNone) p -= k;
}

uint64_t DacStream::jumps() const {
  uint64_t j = 0;
  for (const auto& type : series_)
    for (const DacSeries& s : type) j += s.jumps();
  return j;
}

}  // namespace fgmcal
