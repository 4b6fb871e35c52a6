// The exact spin-tone removal of a CSV input (SpinTonePlan): every row kept
// in the collected series, the mission's algorithm over each, the rows
// written in input order (formatted on the machine's cores).
#include <cerrno>
#include <cstring>
#include <vector>

#include "collected_series.h"
#include "fgmcal/calibrated_csv.h"
#include "fgmcal/csv_apply.h"
#include "fgmcal/offline_products.h"
#include "fgmcal/thread_pool.h"

namespace fgmcal {

SpinTonePlan::SpinTonePlan() {
  for (auto& s : series_) s = std::make_unique<CollectedSeries>();
}
SpinTonePlan::~SpinTonePlan() = default;
SpinTonePlan::SpinTonePlan(SpinTonePlan&&) noexcept = default;

void SpinTonePlan::collect(DataType type, double t, double x, double y, double z, uint32_t flags, double cal_time,
                           const PhaseReference& phase) {
  CollectedSeries& s = *series_[static_cast<size_t>(type)];
  s.t.push_back(t);
  s.x.push_back(x);
  s.y.push_back(y);
  s.z.push_back(z);
  s.flags.push_back(flags);
  s.cal_time.push_back(cal_time);
  s.phase.push_back(phase);
  order_.push_back(static_cast<uint8_t>(type));
}

void SpinTonePlan::solve(const CalFile& cal) {
  for (size_t k = 0; k < series_.size(); ++k) remove_spin_tone(*series_[k], static_cast<DataType>(k), cal);
  solved_ = true;
}

Status SpinTonePlan::format_slice(size_t r0, size_t r1, std::array<size_t, 3> pos, CalibratedCsvColumns cols,
                                  OfflineProducts* products, char* text, size_t* bytes) const {
  char* p = text;
  for (size_t r = r0; r < r1; ++r) {
    const CollectedSeries& s = *series_[order_[r]];
    const size_t i = pos[order_[r]]++;
    CalibratedRow row;
    row.t = s.t[i];
    row.x = s.x[i];
    row.y = s.y[i];
    row.z = s.z[i];
    row.flags = s.flags[i] | (s.tone_mask[i] ? kFlagSpinTone : 0u);
    row.cal_time = s.cal_time[i];
    row.tone_x = s.tone_x[i];
    row.tone_y = s.tone_y[i];
    if (products) {
      const auto type = static_cast<DataType>(order_[r]);
      if (Status st = products->on_row(data_type_name(type), row, s.phase[i]); !st.is_ok()) return st;
    }
    if (text) p = write_calibrated_row(p, row, cols);
  }
  *bytes = text ? static_cast<size_t>(p - text) : 0;
  return Status::ok();
}

Status SpinTonePlan::write(std::FILE* out, CsvApplyStats* stats, OfflineProducts* products) {
  CalibratedCsvColumns cols{.frame = false, .spin_tone = true};
  if (products) cols = products->columns(cols);
  if (out && std::fputs(calibrated_csv_header(cols).c_str(), out) < 0)
    return Status::io_error(std::string("output: write failed: ") + std::strerror(errno));
  for (const auto& s : series_)
    for (uint8_t m : s->tone_mask) stats->spin_tone_corrected += m;
  // Formatting the numbers is most of the cost here: slices of rows are
  // formatted at once on the process's threads (ThreadPool::shared()) into
  // their own buffers and written in order. The products take rows in order
  // (the spin fits): then one.
  ThreadPool& pool = ThreadPool::shared();
  const size_t workers = products ? 1 : pool.width();
  constexpr size_t kSlice = 32768;
  std::vector<std::vector<char>> text(workers, std::vector<char>(out ? kSlice * kMaxCalibratedRowChars : 0));
  std::vector<size_t> bytes(workers);
  std::vector<Status> status(workers, Status::ok());
  std::array<size_t, 3> at{};  // next row of each series
  for (size_t r0 = 0; r0 < order_.size(); r0 += workers * kSlice) {
    std::array<size_t, 3> pos = at;
    std::vector<std::array<size_t, 3>> starts(workers);
    std::vector<std::pair<size_t, size_t>> range(workers);
    for (size_t w = 0; w < workers; ++w) {
      const size_t a0 = std::min(order_.size(), r0 + w * kSlice), a1 = std::min(order_.size(), a0 + kSlice);
      starts[w] = pos;
      range[w] = {a0, a1};
      for (size_t r = a0; r < a1; ++r) ++pos[order_[r]];
    }
    at = pos;
    const auto format = [&](size_t w) {
      status[w] = format_slice(range[w].first, range[w].second, starts[w], cols, products,
                               out ? text[w].data() : nullptr, &bytes[w]);
    };
    pool.parallel_for(workers, format);
    for (size_t w = 0; w < workers; ++w) {
      if (!status[w].is_ok()) return status[w];
      if (out && std::fwrite(text[w].data(), 1, bytes[w], out) != bytes[w])
        return Status::io_error(std::string("output: write failed: ") + std::strerror(errno));
    }
  }
  return Status::ok();
}

}  // namespace fgmcal
