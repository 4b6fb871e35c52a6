#include "fgmcal/part_file.h"

#include <cerrno>
#include <cstring>
#include <utility>

namespace fgmcal {

Result<PartFile> PartFile::open(const std::string& path, size_t buffer) {
  PartFile p = named(path);
  p.file_ = std::fopen(p.part_.c_str(), "wb");
  if (!p.file_) {
    p.pending_ = false;
    return Status::io_error(p.part_ + ": cannot open for writing: " + std::strerror(errno));
  }
  if (buffer > 0) {
    p.buf_ = std::make_unique<char[]>(buffer);
    std::setvbuf(p.file_, p.buf_.get(), _IOFBF, buffer);
  }
  return p;
}

PartFile PartFile::named(const std::string& path) {
  PartFile p;
  p.path_ = path;
  p.part_ = path + ".part";
  p.pending_ = true;
  return p;
}

PartFile::PartFile(PartFile&& o) noexcept {
  *this = std::move(o);
}

PartFile& PartFile::operator=(PartFile&& o) noexcept {
  if (this != &o) {
    abandon();
    path_ = std::move(o.path_);
    part_ = std::move(o.part_);
    file_ = std::exchange(o.file_, nullptr);
    buf_ = std::move(o.buf_);
    pending_ = std::exchange(o.pending_, false);
  }
  return *this;
}

PartFile::~PartFile() {
  abandon();
}

Status PartFile::commit() {
  if (file_) {
    const bool flushed = std::fflush(file_) == 0 && !std::ferror(file_);
    const int err = errno;
    const bool closed = std::fclose(file_) == 0;
    file_ = nullptr;
    if (!flushed || !closed) {
      abandon();
      return Status::io_error(part_ + ": write failed: " + std::strerror(flushed ? errno : err));
    }
  }
  if (std::rename(part_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    abandon();
    return Status::io_error(path_ + ": cannot rename " + part_ + ": " + std::strerror(err));
  }
  pending_ = false;
  return Status::ok();
}

void PartFile::abandon() {
  if (file_) {
    std::fclose(file_);
    file_ = nullptr;
  }
  if (pending_) std::remove(part_.c_str());
  pending_ = false;
}

}  // namespace fgmcal
