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
  size_t i = from;
  while (i < rows.size()) {
    corr[i] = DacCorrection{};
    if (rows[i].missing) {  // not a sample of the series (calibrate_csv skips it too)
      ++i;
      continue;
    }
    // A run of rows of one data type goes through DacSeries::run at once (its
    // vectorised steady path far from the thresholds), as the daemon's frames do.
    const DataType type = rows[i].params.type;
    size_t end = i + 1;
    while (end < rows.size() && !rows[end].missing && rows[end].params.type == type) ++end;
    for (size_t k = i + 1; k < end; ++k) corr[k] = DacCorrection{};
    take_run(rows, i, end, corr);
    i = end;
  }
  return ready(rows.size());
}

void DacStream::take_run(std::span<const CsvSample> rows, size_t begin, size_t end, std::span<DacCorrection> corr) {
  const auto t = static_cast<size_t>(rows[begin].params.type);
  const size_t n = end - begin;
  if (work_.size() < n) work_.resize(n);
  for (size_t c = 0; c < 3; ++c) {
    DacSeries& s = series_[t][c];
    const DacSeries before = s;
    for (size_t k = 0; k < n; ++k) work_[k] = rows[begin + k].b[c];
    int32_t first_final = 0;
    (void)s.run(std::span<int32_t>(work_.data(), n), rows[begin].params.rate_hz, &first_final);
    // run() adds each correction to its count, saturating at the int32 range:
    // where a count reached a limit the difference is not the correction, so
    // the run is taken again sample by sample (push gives them as values).
    bool saturated = false;
    for (size_t k = 0; k + 1 < n; ++k) {
      const int32_t w = work_[k];
      saturated |= w == std::numeric_limits<int32_t>::max() || w == std::numeric_limits<int32_t>::min();
    }
    // The previous sample's final correction; none is pending when it was the
    // first of its series or was settled by a look ahead (settle()), which gave
    // this same value.
    const size_t pending = pending_[t];
    if (!saturated) {
      if (pending != kNone) corr[pending][c] = first_final;
      for (size_t k = 0; k + 1 < n; ++k)
        corr[begin + k][c] = static_cast<int32_t>(static_cast<int64_t>(work_[k]) - rows[begin + k].b[c]);
      continue;
    }
    s = before;
    size_t prev = pending;
    for (size_t k = 0; k < n; ++k) {
      const int32_t fin = s.push(rows[begin + k].b[c], rows[begin + k].params.rate_hz);
      if (prev != kNone) corr[prev][c] = fin;
      prev = begin + k;
    }
  }
  pending_[t] = end - 1;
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
