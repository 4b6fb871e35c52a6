#include "fgmcal/calibrated_csv.h"

#include <charconv>
#include <cstring>

#include "fgmcal/cal_file.h"
#include "fgmcal/check.h"

namespace fgmcal {

std::string_view calibrated_csv_header(CalibratedCsvColumns c) {
  if (c.frame) {
    return c.spin_tone ? "time,bx,by,bz,flags,cal_time,probe,sequence,spin_tone_x,spin_tone_y\n"
                       : "time,bx,by,bz,flags,cal_time,probe,sequence\n";
  }
  return c.spin_tone ? "time,bx,by,bz,flags,cal_time,spin_tone_x,spin_tone_y\n" : "time,bx,by,bz,flags,cal_time\n";
}

char* write_calibrated_row(char* p, const CalibratedRow& r, CalibratedCsvColumns c) {
  FGMCAL_DCHECK(r.probe.size() <= 16, "a probe name longer than the row budget");
  p = write_double(p, r.t);
  for (double v : {r.x, r.y, r.z}) {
    *p++ = ',';
    p = write_double(p, v);
  }
  *p++ = ',';
  p = std::to_chars(p, p + 12, r.flags).ptr;
  *p++ = ',';
  p = write_double(p, r.cal_time);
  if (c.frame) {
    *p++ = ',';
    std::memcpy(p, r.probe.data(), r.probe.size());
    p += r.probe.size();
    *p++ = ',';
    p = std::to_chars(p, p + 24, r.sequence).ptr;
  }
  if (c.spin_tone) {
    *p++ = ',';
    p = write_double(p, r.tone_x);
    *p++ = ',';
    p = write_double(p, r.tone_y);
  }
  *p++ = '\n';
  return p;
}

}  // namespace fgmcal
