#include "fgmcal/spin_fit_csv.h"

#include <charconv>

#include "fgmcal/cal_file.h"

namespace fgmcal {

std::string spin_fit_csv_header(bool gse, bool gsm) {
  std::string h = "time,bx,by,bz,a,sigma,npoints";
  if (gse) h += ",bx_gse,by_gse,bz_gse";
  if (gsm) h += ",bx_gsm,by_gsm,bz_gsm";
  return h + "\n";
}

char* write_spin_fit_row(char* p, const SpinFitRow& r) {
  p = write_double(p, r.time);
  for (double v : {r.bx, r.by, r.bz, r.a, r.sigma}) {
    *p++ = ',';
    p = write_double(p, v);
  }
  *p++ = ',';
  p = std::to_chars(p, p + 12, r.npoints).ptr;
  for (const double* v : {r.gse, r.gsm}) {
    if (!v) continue;
    for (int k = 0; k < 3; ++k) {
      *p++ = ',';
      p = write_double(p, v[k]);
    }
  }
  *p++ = '\n';
  return p;
}

}  // namespace fgmcal
