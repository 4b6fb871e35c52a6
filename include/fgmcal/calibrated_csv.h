// The calibrated-CSV format, one declaration for every producer (`fgmcal
// apply` on CSV and on recordings, fgm-sub --csv), whose outputs the
// bit-identical live/replay/offline tests compare byte for byte:
//   time,bx,by,bz,flags,cal_time[,probe,sequence][,spin_tone_x,spin_tone_y]
//     [,bx_dsl,by_dsl,bz_dsl][,bx_gse,by_gse,bz_gse][,bx_gsm,by_gsm,bz_gsm]
// Numbers are the shortest text that parses back to the same double
// (write_double), "nan" where not calibrated; flags in decimal.
// Thread-safety: pure functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace fgmcal {

struct CalibratedCsvColumns {
  bool frame = false;                          // probe,sequence (the frame a row came from: recordings, live)
  bool spin_tone = false;                      // spin_tone_x,spin_tone_y (the offsets subtracted, nT)
  bool dsl = false, gse = false, gsm = false;  // the vector in these systems too (coordinates.h)
};

// The header line, with its line end.
std::string calibrated_csv_header(CalibratedCsvColumns c);

struct CalibratedRow {
  double t = 0, x = 0, y = 0, z = 0;
  uint32_t flags = 0;
  double cal_time = 0;
  std::string_view probe;                                             // with columns.frame
  uint64_t sequence = 0;                                              // with columns.frame
  double tone_x = 0, tone_y = 0;                                      // with columns.spin_tone
  double dsl[3] = {0, 0, 0}, gse[3] = {0, 0, 0}, gsm[3] = {0, 0, 0};  // with columns.dsl, .gse, .gsm
};

// Longest row write_calibrated_row writes for a probe name of at most 16 bytes
// (18 numbers of kMaxDoubleChars, flags, sequence, separators).
inline constexpr size_t kMaxCalibratedRowChars = 672;

// Writes `r` as one line (with its line end) at `p`; returns the end.
// REQUIRES: kMaxCalibratedRowChars bytes at p; r.probe.size() <= 16.
char* write_calibrated_row(char* p, const CalibratedRow& r, CalibratedCsvColumns c);

}  // namespace fgmcal
