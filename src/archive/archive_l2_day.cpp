#include "details/archive_l2_day.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <vector>

#include "details/archive_sql.h"
#include "fgmcal/archive.h"
#include "fgmcal/calibrator.h"
#include "fgmcal/iso_time.h"
#include "fgmcal/l2_cdf.h"
#include "fgmcal/spin_fit_cdf.h"

namespace fgmcal::details {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kDay = 86400.0;
// Frames are read a quarter of an hour at a time: memory stays that of 15 min
// of FGH (128 Hz, four systems: ~11 MB) whatever the day holds.
constexpr double kChunk = 900.0;

// The dataset's data type as an index 0..2 (kDataTypes), 3 for the spin fits (fgs), or -1.
int type_index(const std::string& s) {
  for (int i = 0; i < 3; ++i)
    if (s == kDataTypes[i]) return i;
  return s == "fgs" ? 3 : -1;
}

int system_index(const std::string& s) {
  for (int i = 0; i < 4; ++i)
    if (s == kCoordinates[i]) return i;
  return -1;
}

// A stored frame copied out of its row (the reader's pointers last one row).
struct Frame {
  double start = 0, rate = 0, cal_time = 0;
  uint32_t n = 0, flags = 0;
  std::vector<double> x, y, z;
};

Frame copy_of(const StoredFrame& f) {
  Frame c{f.start_time, f.sample_rate, f.cal_time, f.samples, f.flags, {}, {}, {}};
  for (auto [dst, src] : {std::pair{&c.x, f.bx}, std::pair{&c.y, f.by}, std::pair{&c.z, f.bz}}) {
    dst->resize(f.samples);
    std::memcpy(dst->data(), src, f.samples * sizeof(double));  // unaligned little-endian doubles
  }
  return c;
}

using Sets = std::array<std::array<const DatasetInfo*, 4>, 4>;  // [type][system]

// The frames of one data type whose first sample is in [lo, hi) (for the
// day's first chunk also those begun before it), grouped by that time: the
// SSL, DSL, GSE and GSM frames of one raw frame share it.
Result<std::map<double, std::array<std::optional<Frame>, 4>>> read_chunk(ArchiveReader& r,
                                                                         const std::array<const DatasetInfo*, 4>& sets,
                                                                         double lo, double hi, bool first) {
  std::map<double, std::array<std::optional<Frame>, 4>> out;
  for (int c = 0; c < 4; ++c) {
    if (!sets[c]) continue;
    Status st = r.frames(*sets[c], lo, hi, [&](const StoredFrame& f) {
      if (f.start_time >= hi) return false;
      if (f.start_time >= lo || first) out[f.start_time][c] = copy_of(f);
      return true;
    });
    if (!st.is_ok()) return st;
  }
  return out;
}

Status write_type(ArchiveReader& r, const std::array<const DatasetInfo*, 4>& sets, DataType type, double day0,
                  L2CdfWriter& w, uint64_t* rows) {
  for (double lo = day0; lo < day0 + kDay; lo += kChunk) {
    auto chunk = read_chunk(r, sets, lo, lo + kChunk, lo == day0);
    if (!chunk.is_ok()) return chunk.status();
    for (const auto& [t0, by_system] : chunk.value()) {
      // The frame that sets times, flags and cal_time: SSL where archived.
      const Frame* base = nullptr;
      for (const auto& f : by_system)
        if (f && !base) base = &*f;
      const TimeAxis axis{base->start, base->rate, {}};
      for (uint32_t i = 0; i < base->n; ++i) {
        const double t = axis.at(i);
        if (t < day0) continue;
        if (t >= day0 + kDay) break;
        CalibratedRow row;
        row.t = t;
        row.flags = base->flags;
        row.cal_time = base->cal_time;
        double* dst[4] = {nullptr, row.dsl, row.gse, row.gsm};
        double ssl[3];
        dst[0] = ssl;
        for (int c = 0; c < 4; ++c) {
          const auto& f = by_system[c];
          const bool have = f && f->n == base->n && f->rate == base->rate;
          dst[c][0] = have ? f->x[i] : kNaN;
          dst[c][1] = have ? f->y[i] : kNaN;
          dst[c][2] = have ? f->z[i] : kNaN;
        }
        row.x = ssl[0];
        row.y = ssl[1];
        row.z = ssl[2];
        if (Status st = w.row(type, row); !st.is_ok()) return st;
        ++*rows;
      }
    }
  }
  return Status::ok();
}

Status write_fits(ArchiveReader& r, const std::array<const DatasetInfo*, 4>& sets, const std::string& probe,
                  double day0, SpinFitCdfWriter& w, uint64_t* rows) {
  // A fit is one sample at its time in each of fgs_dsl, _gse, _gsm.
  std::map<double, std::array<std::array<double, 3>, 3>> fits;
  for (int c = 1; c < 4; ++c) {
    if (!sets[c]) continue;
    Status st = r.frames(*sets[c], day0, day0 + kDay, [&](const StoredFrame& f) {
      if (f.start_time >= day0 + kDay) return false;
      if (f.start_time < day0 || f.samples < 1) return true;
      auto& v =
          fits.try_emplace(
                  f.start_time,
                  std::array<std::array<double, 3>, 3>{{{kNaN, kNaN, kNaN}, {kNaN, kNaN, kNaN}, {kNaN, kNaN, kNaN}}})
              .first->second[c - 1];
      std::memcpy(&v[0], f.bx, sizeof(double));
      std::memcpy(&v[1], f.by, sizeof(double));
      std::memcpy(&v[2], f.bz, sizeof(double));
      return true;
    });
    if (!st.is_ok()) return st;
  }
  std::map<double, StoredFitStats> stats;
  if (Status st = r.spin_fit_stats(probe, day0, day0 + kDay, [&](const StoredFitStats& s) { stats[s.time] = s; });
      !st.is_ok())
    return st;
  for (const auto& [t, v] : fits) {
    const auto s = stats.find(t);
    SpinFitRow row{
        t, v[0][0], v[0][1], v[0][2], kNaN, kNaN, 0, sets[2] ? v[1].data() : nullptr, sets[3] ? v[2].data() : nullptr};
    if (s != stats.end()) {
      row.a = s->second.a;
      row.sigma = s->second.sigma;
      row.npoints = s->second.npoints;
    }
    if (Status st = w.row(row); !st.is_ok()) return st;
    ++*rows;
  }
  return Status::ok();
}

std::string yyyymmdd(int64_t day) {
  const CivilDate d = civil_from_days(day);
  char buf[48];
  std::snprintf(buf, sizeof buf, "%04lld%02u%02u", d.year, d.month, d.day);
  return buf;
}

}  // namespace

Result<L2DayWritten> write_archive_l2_day(const std::string& db, const std::string& probe, int64_t day,
                                          const std::string& root, const std::string& generated_by) {
  auto r = ArchiveReader::open(db);
  if (!r.is_ok()) return r.status();
  // One state of the archive for the whole file: frames stored meanwhile wait for the next write.
  if (Status st = r.value().begin_snapshot(); !st.is_ok()) return st;
  auto datasets = r.value().datasets();
  if (!datasets.is_ok()) return datasets.status();
  Sets sets{};
  const double day0 = static_cast<double>(day) * kDay;
  bool any = false;
  for (const DatasetInfo& d : datasets.value()) {
    const int t = type_index(d.datatype), c = system_index(d.coordinates);
    if (d.probe != probe || t < 0 || c < 0 || d.stop <= day0 || d.start >= day0 + kDay) continue;
    sets[t][c] = &d;
    any = true;
  }
  L2DayWritten out;
  if (!any) return out;
  CalibratedCsvColumns cols;
  for (int t = 0; t < 3; ++t) {
    cols.dsl = cols.dsl || sets[t][1];
    cols.gse = cols.gse || sets[t][2];
    cols.gsm = cols.gsm || sets[t][3];
  }
  out.path = l2_day_path(root, probe, yyyymmdd(day));
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(out.path).parent_path(), ec);
  if (ec) return Status::io_error(out.path + ": cannot create its directory: " + ec.message());
  auto l2 = L2CdfWriter::create(out.path, {probe, cols, 0, db, generated_by, {}});
  if (!l2.is_ok()) return l2.status();
  for (int t = 0; t < 3; ++t) {
    if (Status st = write_type(r.value(), sets[t], static_cast<DataType>(t), day0, *l2.value(), &out.samples[t]);
        !st.is_ok())
      return st;
  }
  if (sets[3][1]) {
    auto fits = SpinFitCdfWriter::attach(l2.value()->file(), probe, sets[3][2] != nullptr, sets[3][3] != nullptr);
    if (!fits.is_ok()) return fits.status();
    if (Status st = write_fits(r.value(), sets[3], probe, day0, *fits.value(), &out.fits); !st.is_ok()) return st;
    if (Status st = fits.value()->close(); !st.is_ok()) return st;
  }
  if (out.samples[0] + out.samples[1] + out.samples[2] + out.fits == 0) {
    out.path.clear();  // datasets span the day but no sample falls in it: no file
    return out;
  }
  if (Status st = l2.value()->close(); !st.is_ok()) return st;
  return out;
}

}  // namespace fgmcal::details
