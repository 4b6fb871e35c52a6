// The spin-fit CSV format, one declaration for its producers (`fgmcal apply
// --spin-fits`, fgm-sub on an fgs/<probe> topic), whose outputs the live ==
// offline tests compare byte for byte:
//   time,bx,by,bz,a,sigma,npoints[,bx_gse,by_gse,bz_gse][,bx_gsm,by_gsm,bz_gsm]
// Numbers in shortest round-trip form (write_double), "nan" where no fit.
// Thread-safety: pure functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace fgmcal {

// The header line, with its line end.
std::string spin_fit_csv_header(bool gse, bool gsm);

struct SpinFitRow {
  double time = 0, bx = 0, by = 0, bz = 0, a = 0, sigma = 0;
  uint32_t npoints = 0;
  const double* gse = nullptr;  // 3 values, or null: no GSE columns
  const double* gsm = nullptr;
};

inline constexpr size_t kMaxSpinFitRowChars = 16 * 33;

// Writes one line at p; returns its end. REQUIRES: kMaxSpinFitRowChars bytes at p.
char* write_spin_fit_row(char* p, const SpinFitRow& r);

}  // namespace fgmcal
