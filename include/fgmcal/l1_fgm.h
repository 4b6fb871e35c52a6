// The mission's L1 FGM CDF (th?_l1_fgm_YYYYMMDD_v01.cdf) as fgmcal reads it
// (CDF.md s.2): per data type D in fgl, fgh, fge, the counts th?_D [N,3], the
// sample times th?_D_time (unix s), the 16-byte packet headers th?_D_hed
// with th?_D_hed_time. DEPEND_0 is never used (the mission's is virtual).
//
// Which header applies to a sample is the mission's rule (thm_cal_fgm.pro
// L596-600, L681-687): start at header 0; for each sample j in file order,
// while t[j] > hed_time[i] and i < n_hed - 1, advance i. A sample takes the
// first header whose time is >= its own, or the last one; the index never
// moves back.
//
// Each sample becomes a CsvSample with the header's acquisition state (rate,
// ranges, mode, filter: fgm_header.h; FGE filter 0, as a frame's header
// gives them to the daemon), no phase reference and the cal
// record's spin period, so `fgmcal apply` runs the same pipeline as for CSV.
// Errors read "<file>: <variable>: <what>".
// Thread-safety: pure functions.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "fgmcal/cdf.h"
#include "fgmcal/csv_samples.h"
#include "fgmcal/fgm_header.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct L1Series {
  DataType type = DataType::kFgl;
  std::vector<CsvSample> rows;                   // in file order
  std::vector<std::array<uint8_t, 16>> headers;  // th?_D_hed
  std::vector<double> header_times;              // th?_D_hed_time
  std::vector<uint32_t> header_of_row;           // the header in force for each row
};

// The probe named by an L1 file name ("tha" from ".../tha_l1_fgm_20080301_v01.cdf"), or "".
std::string probe_from_l1_name(const std::string& path);

// Reads the data types present for `probe` (or only `only`). A type is
// present when th?_D exists; it is an error when its times or headers are
// missing or disagree in count, when counts are not [N,3] integers, or
// when `only` is absent from the file.
Result<std::vector<L1Series>> read_l1_fgm(const cdf::CdfFile& file, const std::string& probe,
                                          std::optional<DataType> only);

}  // namespace fgmcal
