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
  if (a.path == "-") {
    o->file_ = stdout;
  } else {
    o->tmp_ = a.path + ".part";
    o->file_ = std::fopen(o->tmp_.c_str(), "wb");
    if (!o->file_) return Status::io_error(o->tmp_ + ": cannot open for writing: " + std::strerror(errno));
  }
  constexpr size_t kBuf = 1 << 20;
  o->buf_ = std::make_unique<char[]>(kBuf);
  std::setvbuf(o->file_, o->buf_.get(), _IOFBF, kBuf);
  return o;
}

ApplyOutput::~ApplyOutput() {
  if (file_ && file_ != stdout) {
    std::fclose(file_);
    std::remove(tmp_.c_str());
  }
}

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
  const bool flushed = std::fflush(file_) == 0;
  if (file_ == stdout) {
    file_ = nullptr;
    if (run.is_ok() && !flushed) return Status::io_error(std::string("stdout: write failed: ") + std::strerror(errno));
    return run;
  }
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (run.is_ok() && (!flushed || !closed)) run = Status::io_error(tmp_ + ": write failed: " + std::strerror(errno));
  if (!run.is_ok()) {
    std::remove(tmp_.c_str());
    return run;
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    std::remove(tmp_.c_str());
    return Status::io_error(path_ + ": cannot rename " + tmp_ + ": " + std::strerror(errno));
  }
  return run;
}

}  // namespace fgmcal
