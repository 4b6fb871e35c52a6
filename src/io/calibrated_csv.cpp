#include "fgmcal/calibrated_csv.h"

#include <charconv>
#include <cstring>
#include <utility>

#include "fgmcal/cal_file.h"
#include "fgmcal/check.h"

namespace fgmcal {

std::string calibrated_csv_header(CalibratedCsvColumns c) {
  std::string h = "time,bx,by,bz,flags,cal_time";
  if (c.frame) h += ",probe,sequence";
  if (c.spin_tone) h += ",spin_tone_x,spin_tone_y";
  if (c.dsl) h += ",bx_dsl,by_dsl,bz_dsl";
  if (c.gse) h += ",bx_gse,by_gse,bz_gse";
  if (c.gsm) h += ",bx_gsm,by_gsm,bz_gsm";
  return h + "\n";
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
  for (const auto& [on, v] : {std::pair{c.dsl, r.dsl}, std::pair{c.gse, r.gse}, std::pair{c.gsm, r.gsm}}) {
    if (!on) continue;
    for (int k = 0; k < 3; ++k) {
      *p++ = ',';
      p = write_double(p, v[k]);
    }
  }
  *p++ = '\n';
  return p;
}

}  // namespace fgmcal
