// SpinHarmonicSource: the spin-harmonic tables (spin_harmonics.h) as the
// mission keeps them in files: one file for every probe and month, or a
// directory of the mission's monthly files and default files (in the
// directory itself or below it in th?/l1/fgm/0000/spin_cal/, the mission's
// layout). A month's table is its monthly file, else the probe's default.
// Also the files of the tables and of the shadow intervals, read whole.
// Thread-safety: a SpinHarmonicSource is used by one thread (it loads tables
// lazily); the functions are reentrant.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "fgmcal/spin_harmonics.h"
#include "fgmcal/status.h"

namespace fgmcal {

// The table in the file at `path` (SpinHarmonicTable::parse), or why not (the
// file unreadable, or its file:line).
Result<SpinHarmonicTable> load_spin_harmonic_table(const std::string& path);
// The shadow intervals in the CSV file at `path` (ShadowIntervals::parse).
Result<ShadowIntervals> load_shadow_intervals(const std::string& path);

// The mission's monthly file name: th<p>_<YYYYMM>01_<YYYYMM><last day>_avgdist.txt.
std::string spin_harmonic_month_file(size_t probe, int year, int month);
// th<p>_default_avgdist.txt
std::string spin_harmonic_default_file(size_t probe);

class SpinHarmonicSource final : public SpinHarmonicTables {
 public:
  // REQUIRES: path names an existing file or directory.
  explicit SpinHarmonicSource(std::string path);
  // The table of `probe` for the UTC month of t, or an error naming the month
  // and the files looked for (no monthly file and no default), or the bad
  // table's file:line. Loads each file once and remembers each month's
  // answer, a table or the miss: a month without a table costs a lookup a
  // sample after its first, nothing allocated (the miss's Status is shared).
  Result<const SpinHarmonicTable*> table_for(size_t probe, double t) override;
  // Loads every table of the path now (each probe's monthly and default
  // files): table_for does no I/O afterwards (the daemon's worker). Returns
  // the first bad table's file:line.
  Status preload();
  const std::string& path() const { return path_; }

 private:
  // A month's answer: its table, or null and why (the files looked for).
  struct Month {
    const SpinHarmonicTable* table = nullptr;
    Status missing;
  };
  Result<const SpinHarmonicTable*> load_once(const std::string& file);
  // Looks for the month's file, then the default; an error only for a bad table.
  Result<Month> find_month(size_t probe, int year, int month);
  static Result<const SpinHarmonicTable*> answer(const Month& m);
  std::string path_;
  bool is_dir_ = false;
  std::shared_ptr<const SpinHarmonicTable> single_;
  std::map<std::string, std::shared_ptr<const SpinHarmonicTable>> files_;  // by path; null: not there
  std::map<std::pair<size_t, int>, Month> months_;                         // (probe, year*12+month-1)
  bool preloaded_ = false;
  // The month of the last answer (in months_, whose nodes stay put): [last_lo_, last_hi_) unix s.
  size_t last_probe_ = 0;
  double last_lo_ = 0.0, last_hi_ = 0.0;
  const Month* last_ = nullptr;
};

}  // namespace fgmcal
