// One probe's daily L2 file from what the archive holds (issue 36 step 4;
// CDF.md section 6), for fgm-archive's live tree (live_l2.h). The file has
// the layout `fgmcal l2` writes (l2_cdf.h, spin_fit_cdf.h): for each data
// type archived that day thP_fg{l,h,e}_{time,epoch,ssl,dsl,gse,gsm,btotal,
// flags,cal_time}, and the spin fits as thP_fgs_*. Each row is a stored
// sample, exactly: its time is the wire contract's (TimeAxis::at over the
// frame's start and rate), its vectors the frames' doubles, a vector system
// the day has no frame of is NaN; flags and cal_time are the frame's. A
// sample belongs to the UT day its time is in, whatever frame carries it.
// Private to the archive.
#pragma once

#include <cstdint>
#include <string>

#include "fgmcal/status.h"

namespace fgmcal::details {

struct L2DayWritten {
  std::string path;          // empty: the archive holds nothing of that day (no file written)
  uint64_t samples[3] = {};  // rows of FGL, FGH, FGE
  uint64_t fits = 0;         // rows of thP_fgs
};

// Writes the file of `probe` ("tha".."the") and UT day `day` (floor(unix s /
// 86400)) under `root` from one snapshot of the archive at `db` (written to
// .part and renamed: a reader never sees half a file).
Result<L2DayWritten> write_archive_l2_day(const std::string& db, const std::string& probe, int64_t day,
                                          const std::string& root, const std::string& generated_by);

}  // namespace fgmcal::details
