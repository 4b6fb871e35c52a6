// What `fgmcal apply` writes beyond the SSL waveform (issue 22): the vector in
// DSL, GSE, GSM as extra columns of each row (--coordinates), and the spin
// fits of each series to their own CSV (--spin-fits). One unit for the CSV
// and the recording paths, so each product is computed once for both.
//
// Rows without a phase reference get NaN in DSL, GSE and GSM (the daemon
// publishes no DSL for such a frame). Outside the attitude's span GSE/GSM are
// extrapolated linearly, as SPEDAS does, and counted.
//
// Spin-fit files: header `time,bx,by,bz,a,sigma,npoints` (bx, by, bz in DSL),
// then bx_gse,... and bx_gsm,... where --coordinates asks for them; or, for a
// path ending in .cdf, an ISTP CDF (spin_fit_cdf.h). The first series met
// (data type, or probe and data type for recordings) is written to the given
// path, any other to `<path without .csv/.cdf>_<series>.csv/.cdf`.
// Thread-safety: one OfflineProducts per thread.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fgmcal/calibrated_csv.h"
#include "fgmcal/coordinates.h"
#include "fgmcal/part_file.h"
#include "fgmcal/spin_fit.h"
#include "fgmcal/spin_fit_cdf.h"
#include "fgmcal/status.h"

namespace fgmcal {

struct ProductOptions {
  bool dsl = false, gse = false, gsm = false;
  std::shared_ptr<const Attitude> attitude;  // REQUIRES: set when gse or gsm
  std::string spin_fits_path;                // empty: no spin fits; *.cdf: an ISTP CDF (spin_fit_cdf.h)
  std::string probe;                         // a CDF's names (a series "thX_..." names its own)
  std::string source, generated_by;          // a CDF's TEXT and Generated_by
  // Instead of spin_fits_path: every fit of the (one) series into this writer
  // of a file another owns (the daily L2 file's thP_fgs_*); not closed here.
  SpinFitCdfWriter* shared_fits = nullptr;
  bool spin_fits() const { return !spin_fits_path.empty() || shared_fits; }
  bool any() const { return dsl || gse || gsm || spin_fits(); }
};

// Parses --coordinates: a comma-separated subset of ssl,dsl,gse,gsm.
Status parse_coordinates(const std::string& list, ProductOptions* out);

// `fgmcal apply`'s --coordinates, --attitude (a CSV or a state CDF,
// attitude_file.h) and --spin-fits as options. Errors: a bad list, GSE or GSM
// without an attitude, an attitude file that does not load.
Result<ProductOptions> product_options(const std::string& coordinates, const std::string& attitude,
                                       const std::string& spin_fits);

struct ProductStats {
  uint64_t no_phase = 0;           // rows without a phase reference (NaN coordinates, no spin)
  uint64_t beyond_attitude = 0;    // rows outside the attitude's span (extrapolated)
  uint64_t spins = 0, fitted = 0;  // spins written; of them with a fit (npoints > 5)
  std::vector<std::string> files;  // spin-fit files written
};

class OfflineProducts {
 public:
  explicit OfflineProducts(ProductOptions o) : o_(std::move(o)) {}
  // The waveform's columns with the coordinates asked for.
  CalibratedCsvColumns columns(CalibratedCsvColumns base) const;
  // Fills row's coordinate columns and feeds the row to its series' spin
  // fitter. `series` names the series (e.g. "fgl", "thb_fgh").
  // A phase that is not valid(): NaN coordinates, no spin. Returns a write
  // error of a spin-fit file.
  Status on_row(const std::string& series, CalibratedRow& row, const PhaseReference& phase);
  // Flushes and closes the spin-fit files (written under .part names and
  // renamed here). Returns the first write error.
  Status finish();
  // Removes the partial spin-fit files of a failed run.
  void abandon();
  const ProductStats& stats() const { return st_; }
  // Every row, its columns filled, is also given to `sink` in input order
  // (`fgmcal apply --out X.cdf`: the rows go there instead of to a CSV). An
  // error it returns ends the run.
  using RowSink = std::function<Status(const std::string& series, const CalibratedRow& row)>;
  void set_row_sink(RowSink sink) { sink_ = std::move(sink); }

 private:
  struct Series {
    std::string name, path;
    SpinFitter fitter;
    PartFile out;                           // a CSV file
    std::unique_ptr<SpinFitCdfWriter> cdf;  // instead of `out` for a *.cdf path
    SpinFitCdfWriter* shared = nullptr;     // ProductOptions::shared_fits
  };
  Result<Series*> series(const std::string& name);
  Status write_fit(Series& s, const SpinFit& f);

  ProductOptions o_;
  RowSink sink_;
  std::vector<std::unique_ptr<Series>> series_;
  ProductStats st_;
  GeoInterpolator geo_;
};

}  // namespace fgmcal
