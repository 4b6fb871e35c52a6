// L2CdfWriter: `fgmcal apply --out X.cdf`, the calibrated rows as an ISTP
// CDF under the mission's L2 names (CDF.md s.3), for probe P and each data
// type D met in the rows:
//   thP_D_time    CDF_DOUBLE     unix s, the row's time bit for bit (DEPEND_TIME)
//   thP_D_epoch   TIME_TT2000    the same instant, leap seconds applied (DEPEND_0)
//   thP_D_ssl     CDF_DOUBLE [3] nT; _dsl, _gse, _gsm as computed (the CSV's columns)
//   thP_D_btotal  CDF_DOUBLE     |B| of the SSL vector
//   thP_D_flags   CDF_INT4       the CSV's flags (support_data)
//   thP_D_cal_time CDF_DOUBLE    unix s of the cal record used (support_data)
//   thP_D_spin_tone CDF_DOUBLE [2] the spin-tone offsets subtracted, when the CSV has them
//   thP_D_labl    CDF_CHAR*2 [3] "bx","by","bz" (LABL_PTR_1 of the vectors; metadata)
// Values are the CSV's doubles unchanged; NaN stays NaN (FILLVAL -1.0E31 is
// declared as ISTP asks; fgmcal never writes it). Rows stay in input order.
// Written under <path>.part and renamed by close() (cdf_writer.h).
// Thread-safety: one writer per thread.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "fgmcal/calibrated_csv.h"
#include "fgmcal/cdf_writer.h"
#include "fgmcal/fgm_header.h"
#include "fgmcal/status.h"

namespace fgmcal {

// The daily L2 file's place in the mission's tree (CDF.md section 6):
// ROOT/thP/l2/fgm/YYYY/thP_l2_fgm_YYYYMMDD_v01.cdf, as SPEDAS and pyspedas look for it.
// REQUIRES: yyyymmdd of 8 digits.
std::string l2_day_path(const std::string& root, const std::string& probe, const std::string& yyyymmdd);

struct L2CdfOptions {
  std::string probe;             // "tha".."the"
  CalibratedCsvColumns columns;  // which vectors and extras the rows carry
  int gzip_level = 0;
  std::string source;                // the input's name, in TEXT
  std::string generated_by;          // e.g. "fgmcal 0.1.0 --profile spedas"
  std::vector<std::string> parents;  // ISTP Parents: the input files (none: no attribute)
};

class L2CdfWriter {
 public:
  static Result<std::unique_ptr<L2CdfWriter>> create(const std::string& path, L2CdfOptions options);
  ~L2CdfWriter();
  // One row of data type `type`, in input order.
  Status row(DataType type, const CalibratedRow& r);
  // Writes the rest and renames the file into place.
  Status close();
  // The file being written, for other series of the same file (the daily L2
  // file's spin fits, SpinFitCdfWriter::attach). Valid until close().
  cdf::CdfWriter& file() { return *w_; }

 private:
  struct Series;
  L2CdfWriter() = default;
  Status declare(DataType type);
  Status flush(Series& s);
  std::unique_ptr<cdf::CdfWriter> w_;
  L2CdfOptions o_;
  std::string path_;
  double first_time_ = std::numeric_limits<double>::quiet_NaN();  // the first row's (Logical_file_id)
  std::unique_ptr<Series> series_[3];
};

}  // namespace fgmcal
