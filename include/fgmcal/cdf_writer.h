// CdfWriter: writes a CDF v3 file (single file, row-major, IBM-PC
// little-endian encoding, zVariables), streaming: records are appended as they
// come and flushed as values records (VVR, or GZIP-compressed CVVR when asked)
// of at most kBlockBytes each, so memory stays flat in the file's size; the
// index (VXR), variable and attribute descriptors are written by close(), and
// the GDR at the file's start is patched then (CDF.md s.5 "What W writes").
//
// The file is written as `<path>.part` and renamed to `path` by a successful
// close(); a writer destroyed without close() removes the partial file, so a
// failed run leaves nothing under the requested name.
// Thread-safety: one writer per thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "fgmcal/cdf.h"
#include "fgmcal/status.h"

namespace fgmcal::cdf {

struct Descriptors;  // cdf_descriptors.cpp

class CdfWriter {
 public:
  static constexpr size_t kBlockBytes = 1 << 22;  // 4 MiB of values per VVR

  struct Options {
    int gzip_level = 0;  // 0: uncompressed; 1..9: each variable's blocks GZIP-compressed (CVVR)
  };

  // Creates `<path>.part`. Returns an I/O error naming the path.
  static Result<std::unique_ptr<CdfWriter>> create(const std::string& path, Options options);
  ~CdfWriter();
  CdfWriter(const CdfWriter&) = delete;
  CdfWriter& operator=(const CdfWriter&) = delete;

  // Declares a zVariable of `type` with `dims` (all varying; empty: scalar);
  // `num_elems` is the string length of a CHAR variable, else 1. Returns its
  // number. REQUIRES: names unique; type_size(type) > 0.
  int add_variable(const std::string& name, Type type, std::vector<int32_t> dims, bool record_varying = true,
                   int32_t num_elems = 1);

  // A global attribute with its entries (numbered 0, 1, ...).
  void global_attribute(const std::string& name, std::vector<AttrValue> entries);
  // The entry of variable attribute `attr` for variable `var` (an attribute
  // used for several variables is one ADR). REQUIRES: var was declared.
  void variable_attribute(const std::string& attr, int var, AttrValue value);

  // Appends `n` records of variable `var` (host byte order, record_bytes
  // each). Returns the first write error.
  Status append(int var, const void* records, size_t n);

  // Flushes the values, writes the descriptors and renames the file into place.
  Status close();

  // Entry values (host byte order).
  static AttrValue text(const std::string& s);
  static AttrValue doubles(const std::vector<double>& v);
  static AttrValue int32s(const std::vector<int32_t>& v);
  static AttrValue tt2000(int64_t v);

 private:
  struct Var;
  struct Attr;
  CdfWriter() = default;
  Status flush(Var& v);
  Status write_at(uint64_t offset, const std::vector<uint8_t>& bytes);
  Status append_bytes(const std::vector<uint8_t>& bytes, uint64_t* offset);
  // close()'s steps (cdf_descriptors.cpp).
  void write_indexes(Descriptors& area, std::vector<int64_t>* cpr_at, std::vector<int64_t>* vxr_at) const;
  void write_vdrs(Descriptors& area, const std::vector<int64_t>& cpr_at, const std::vector<int64_t>& vxr_at) const;
  void write_attributes(Descriptors& area) const;
  Status patch_gdr(uint64_t vdr0, uint64_t adr0);
  Status finish_file();

  std::string path_, part_;
  Options options_;
  std::FILE* file_ = nullptr;
  uint64_t end_ = 0;  // the file's length so far
  bool failed_ = false;
  std::vector<std::unique_ptr<Var>> vars_;
  std::vector<std::unique_ptr<Attr>> attrs_;
};

}  // namespace fgmcal::cdf
