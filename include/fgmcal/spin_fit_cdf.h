// SpinFitCdfWriter: `fgmcal apply --spin-fits X.cdf`, the spin fits as an
// ISTP CDF under the mission's L2 names for probe P (CDF.md s.3):
//   thP_fgs_time   CDF_DOUBLE     unix s of the fit (the CSV's, bit for bit; DEPEND_TIME)
//   thP_fgs_epoch  TIME_TT2000    the same instant (DEPEND_0)
//   thP_fgs_dsl    CDF_DOUBLE [3] nT (bx, by, bz of the CSV); _gse, _gsm when asked
//   thP_fgs_btotal CDF_DOUBLE     |B| of the DSL vector
//   thP_fgs_a, thP_fgs_sigma (CDF_DOUBLE), thP_fgs_npoints (CDF_INT4): the fit (support_data)
//   thP_fgs_labl   CDF_CHAR*2 [3] labels (metadata)
// NaN where a spin has no fit, as in the CSV. Written under <path>.part.
// Thread-safety: one writer per thread.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "fgmcal/cdf_writer.h"
#include "fgmcal/spin_fit_csv.h"
#include "fgmcal/status.h"

namespace fgmcal {

class SpinFitCdfWriter {
 public:
  // `probe` "tha".."the"; gse, gsm: whether rows carry them.
  static Result<std::unique_ptr<SpinFitCdfWriter>> create(const std::string& path, const std::string& probe, bool gse,
                                                          bool gsm, const std::string& source,
                                                          const std::string& generated_by);
  // The same variables in a file another writer owns (the daily L2 file:
  // L2CdfWriter::file()); close() then only writes the rows held.
  // REQUIRES: `file` outlives this writer's close().
  static Result<std::unique_ptr<SpinFitCdfWriter>> attach(cdf::CdfWriter& file, const std::string& probe, bool gse,
                                                          bool gsm);
  Status row(const SpinFitRow& r);
  Status close();

 private:
  SpinFitCdfWriter() = default;
  Status declare(const std::string& probe, bool gse, bool gsm);
  Status flush();
  std::unique_ptr<cdf::CdfWriter> owned_;
  std::string probe_, path_;
  double first_time_ = std::numeric_limits<double>::quiet_NaN();
  cdf::CdfWriter* w_ = nullptr;
  int time_ = -1, epoch_ = -1, dsl_ = -1, gse_ = -1, gsm_ = -1, btotal_ = -1, a_ = -1, sigma_ = -1, npoints_ = -1;
  std::vector<double> t_, v_dsl_, v_gse_, v_gsm_, v_btotal_, v_a_, v_sigma_;
  std::vector<int64_t> v_epoch_;
  std::vector<int32_t> v_npoints_;
};

}  // namespace fgmcal
