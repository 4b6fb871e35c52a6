// PartFile: the one way an output of `fgmcal apply` appears under its name:
// written as <path>.part and renamed onto <path> by commit(), so a reader
// never sees half a file and a failed run leaves nothing under the name (a
// PartFile destroyed or abandoned before commit() removes its .part). The
// CDF writer (cdf_writer.h) keeps the same rule in its own layer.
// Thread-safety: one PartFile per thread.
#pragma once

#include <cstdio>
#include <memory>
#include <string>

#include "fgmcal/status.h"

namespace fgmcal {

class PartFile {
 public:
  PartFile() = default;  // none
  // Creates <path>.part for writing through file(), with a stdio buffer of
  // `buffer` bytes (0: stdio's own).
  static Result<PartFile> open(const std::string& path, size_t buffer = 0);
  // Only the names, for a writer that opens <path>.part itself (a recording).
  static PartFile named(const std::string& path);
  PartFile(PartFile&& o) noexcept;
  PartFile& operator=(PartFile&& o) noexcept;
  ~PartFile();

  std::FILE* file() const { return file_; }  // null for named()
  const std::string& part() const { return part_; }
  const std::string& path() const { return path_; }
  // Flushes and closes the file, then renames it onto path(). Returns the
  // first error naming the file (the .part then removed).
  Status commit();
  // Closes and removes the .part now (a failed run).
  void abandon();

 private:
  std::string path_, part_;
  std::FILE* file_ = nullptr;
  std::unique_ptr<char[]> buf_;
  bool pending_ = false;  // a .part exists that commit() has not renamed
};

}  // namespace fgmcal
