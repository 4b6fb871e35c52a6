#include "fgmcal/csv_input.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>

namespace fgmcal {
namespace {

// The offline DAC correction may read ahead in its input (DacStream::settle);
// stdin is copied to a temporary file first.
Status spool_stdin(TempFile* tmp) {
  const char* dir = std::getenv("TMPDIR");
  std::string tmpl = std::string(dir && *dir ? dir : "/tmp") + "/fgmcal-stdin-XXXXXX";
  const int fd = mkstemp(tmpl.data());
  if (fd < 0) return Status::io_error(tmpl + ": cannot create (" + std::strerror(errno) + ")");
  tmp->path = tmpl;
  std::vector<char> buf(1 << 16);
  while (std::cin.read(buf.data(), static_cast<std::streamsize>(buf.size())) || std::cin.gcount() > 0) {
    const auto n = static_cast<size_t>(std::cin.gcount());
    if (write(fd, buf.data(), n) != static_cast<ssize_t>(n)) {
      close(fd);
      return Status::io_error(tmpl + ": write failed (" + std::strerror(errno) + ")");
    }
  }
  close(fd);
  return Status::ok();
}

}  // namespace

TempFile::~TempFile() {
  if (!path.empty()) std::remove(path.c_str());
}

Status open_csv_input(const CsvInputArgs& a, const CalOptions& opts, const CalFile& cal, const DacTable& dac_table,
                      CsvInput* in) {
  std::string in_path = a.in;
  if (opts.dac_correction) {
    if (cal.probe() < 0) {
      return Status::invalid_argument(
          a.cal +
          ": the DAC correction needs the probe (its tables are per probe): name the cal file "
          "th?_fgmcal.txt, pass --probe, or --dac-correction off");
    }
    if (in_path == "-") {
      if (auto st = spool_stdin(&in->spooled); !st.is_ok()) return st;
      in_path = in->spooled.path;
    }
    in->dac = std::make_unique<DacStream>(dac_table, static_cast<size_t>(cal.probe()));
  }
  auto reader = CsvSampleReader::open(in_path, CsvDefaults{a.rate, cal.probe()});
  if (!reader.is_ok()) return reader.status();
  in->reader = std::move(reader.value());
  return Status::ok();
}

Status open_rows_input(const std::vector<CsvSample>* rows, const std::string& name, const CalOptions& opts,
                       const CalFile& cal, const DacTable& dac_table, CsvInput* in) {
  if (opts.dac_correction) {
    if (cal.probe() < 0)
      return Status::invalid_argument(name +
                                      ": the DAC correction needs the probe: pass --probe or --dac-correction off");
    in->dac = std::make_unique<DacStream>(dac_table, static_cast<size_t>(cal.probe()));
  }
  in->reader = CsvSampleReader::replay(rows, name);
  return Status::ok();
}

}  // namespace fgmcal
