#include "fgmcal/apply_output.h"

#include <cerrno>
#include <cstring>

#include "fgmcal/probe.h"

namespace fgmcal {

bool is_cdf_path(const std::string& p) {
  if (p.size() < 4) return false;
  std::string e = p.substr(p.size() - 4);
  for (char& c : e) c = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  return e == ".cdf";
}

Result<std::unique_ptr<ApplyOutput>> ApplyOutput::open(const ApplyOutputArgs& a) {
  std::unique_ptr<ApplyOutput> o(new ApplyOutput());
  o->path_ = a.path;
  if (a.shared_cdf) {
    o->shared_ = a.shared_cdf;
    return o;
  }
  if (a.path != "-" && is_cdf_path(a.path)) {
    if (probe_index(a.probe) < 0)
      return Status::invalid_argument(a.path +
                                      ": a CDF output needs the probe for its variable names (th?_fgmcal.txt, "
                                      "an L1 file name or --probe)");
    L2CdfOptions l2{a.probe, a.columns, 0, a.source, a.generated_by, {}};
    auto w = L2CdfWriter::create(a.path, l2);
    if (!w.is_ok()) return w.status();
    o->cdf_ = std::move(w.value());
    return o;
  }
  constexpr size_t kBuf = 1 << 20;
  if (a.path != "-") {
    auto p = PartFile::open(a.path, kBuf);
    if (!p.is_ok()) return p.status();
    o->part_ = std::move(p.value());
    o->file_ = o->part_.file();
    return o;
  }
  o->file_ = stdout;
  o->buf_ = std::make_unique<char[]>(kBuf);
  std::setvbuf(o->file_, o->buf_.get(), _IOFBF, kBuf);
  return o;
}

ApplyOutput::~ApplyOutput() = default;  // part_ not committed: removed

void ApplyOutput::attach(OfflineProducts& p) {
  L2CdfWriter* w = shared_ ? shared_ : cdf_.get();
  if (!w) return;
  p.set_row_sink([w](const std::string& series, const CalibratedRow& r) {
    // The series is a data type name for CSV and L1 input (calibrate_csv).
    const auto type = parse_data_type(series);
    if (!type) return Status::invalid_argument("CDF output: series '" + series + "' is not a data type");
    return w->row(*type, r);
  });
}

Status ApplyOutput::finish(Status run) {
  if (shared_) return run;  // its owner closes it
  if (cdf_) {
    if (run.is_ok()) run = cdf_->close();
    cdf_.reset();  // without close() the writer removes its partial file
    return run;
  }
  if (file_ == stdout) {
    const bool flushed = std::fflush(file_) == 0;
    file_ = nullptr;
    if (run.is_ok() && !flushed) return Status::io_error(std::string("stdout: write failed: ") + std::strerror(errno));
    return run;
  }
  file_ = nullptr;
  if (!run.is_ok()) {
    part_.abandon();
    return run;
  }
  return part_.commit();
}

}  // namespace fgmcal
