// CdfFile: a reader of NASA's Common Data Format (CDF v3, and v2.5/2.6/2.7;
// 2.5, magic 0000FFFF, has 2.6's records and is read as 2.6), as the CDF
// Internal Format Description lays it out (../shared/spec/CDF.md s.1, 5).
//
// What it reads: zVariables and rVariables, row-major (and column-major for
// variables with at most one varying dimension, where the two agree), values
// split over any number of VVRs, nested VXR trees, GZIP-compressed variables
// (CVVR) and whole-file GZIP (CCR), big- and little-endian value encodings,
// sparse records (pad or previous), global and variable attributes.
// Not read: VAX/DEC encodings, CDFs before 2.5, multi-file CDFs: open()
// refuses the file. A variable compressed other than by GZIP (RLE, Huffman)
// or column-major with 2+ varying dimensions: open() lists it, read() of it
// is an error naming the file and the variable, its file's other variables
// read normally.
//
// Bounded by the file: every offset, count and size is checked against the
// bytes before use, record chains are cut at a fixed number of links, and a
// variable's decoded size is limited (kMaxValueBytes, and for compressed
// data by the deflate ratio), so a hostile file gives an error, not a crash.
// Errors read "<file>: <variable or record>: <what>".
// Thread-safety: a CdfFile is immutable after open(); const methods may be
// called from any thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fgmcal/status.h"

namespace fgmcal::cdf {

// The CDF data type codes (CDF.md s.5 "Data types").
enum class Type : int32_t {
  kInt1 = 1,
  kInt2 = 2,
  kInt4 = 4,
  kInt8 = 8,
  kUint1 = 11,
  kUint2 = 12,
  kUint4 = 14,
  kReal4 = 21,
  kReal8 = 22,
  kEpoch = 31,
  kEpoch16 = 32,
  kTimeTt2000 = 33,
  kByte = 41,
  kFloat = 44,
  kDouble = 45,
  kChar = 51,
  kUchar = 52,
};

// Bytes of one element of `type` (EPOCH16: 16); 0 for a code CDF does not define.
size_t type_size(int32_t type);
// "CDF_DOUBLE", ... or "type <n>".
std::string type_name(int32_t type);

// The largest decoded variable read (1 GiB of values).
inline constexpr uint64_t kMaxValueBytes = uint64_t{1} << 30;

struct Variable {
  std::string name;
  bool z = true;              // zVariable (else rVariable)
  int32_t type = 0;           // Type code
  int32_t num_elems = 1;      // elements per value (CHAR: the string length)
  std::vector<int32_t> dims;  // the varying dimensions only (what a record holds)
  bool record_varying = true;
  int64_t records = 0;  // MaxRec + 1
  int32_t num = 0;      // the variable's number (attribute entries refer to it)
  // File-internal: where its VDR is.
  uint64_t vdr = 0;
  // Values per record: num_elems x the product of dims.
  uint64_t values_per_record() const;
  uint64_t record_bytes() const { return values_per_record() * type_size(type); }
};

// One attribute entry's value, in host byte order.
struct AttrValue {
  int32_t type = 0;
  int32_t num_elems = 0;
  std::vector<uint8_t> bytes;
  // The text of a CHAR/UCHAR entry (trailing NULs dropped); nullopt otherwise.
  std::optional<std::string> text() const;
  // The i-th element as a double (numeric types); nullopt otherwise.
  std::optional<double> number(size_t i = 0) const;
};

struct Attribute {
  std::string name;
  bool global = true;
  int32_t num = 0;
  // Global: entries by entry number (gaps empty). Variable: (variable number, z?) -> value.
  std::vector<std::optional<AttrValue>> entries;    // global entries, and rVariable entries
  std::vector<std::optional<AttrValue>> z_entries;  // zVariable entries
};

// Memory for values: large blocks 2 MiB-aligned and marked for transparent
// huge pages, since first touching a fresh 100 MB buffer page by page is
// most of a read's cost in a VM (docs/PERFORMANCE.md "CDF").
void* allocate_values(size_t bytes);
void free_values(void* p) noexcept;

// An allocator that leaves new elements uninitialised: a variable's values
// are written once by the reader, and zeroing 100 MB first costs a pass.
template <typename T>
struct UninitAllocator : std::allocator<T> {
  using value_type = T;
  template <typename U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  UninitAllocator() = default;
  template <typename U>
  UninitAllocator(const UninitAllocator<U>&) noexcept {}  // NOLINT: allocator conversion
  T* allocate(size_t n) { return static_cast<T*>(allocate_values(n * sizeof(T))); }
  void deallocate(T* p, size_t) noexcept { free_values(p); }
  template <typename U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
};

// The values of one variable: records x values_per_record elements of its
// type, host byte order, row-major.
struct Values {
  const Variable* var = nullptr;
  std::vector<uint8_t, UninitAllocator<uint8_t>> bytes;
  // Element k as double / int64 (REQUIRES: numeric type; k < element count).
  double as_double(size_t k) const;
  int64_t as_int64(size_t k) const;
  size_t elements() const;
};

class CdfFile {
 public:
  // Reads `path` whole and decodes its structure (not yet the values).
  static Result<CdfFile> open(const std::string& path);
  // Decodes `bytes` (the whole file); `name` is used in messages.
  static Result<CdfFile> parse(std::vector<uint8_t> bytes, std::string name);

  const std::string& name() const { return name_; }
  int version() const { return version_; }  // 2 (2.5 to 2.7) or 3
  bool big_endian() const { return big_endian_; }
  bool row_major() const { return row_major_; }
  bool compressed_file() const { return compressed_file_; }
  const std::vector<Variable>& variables() const { return vars_; }
  const std::vector<Attribute>& attributes() const { return attrs_; }

  // nullptr if there is no variable `name`.
  const Variable* find(std::string_view name) const;
  // Every record of `v`. Errors name the file and the variable.
  Result<Values> read(const Variable& v) const;
  // A global attribute's first entry as text; nullopt if absent or not text.
  std::optional<std::string> global_text(std::string_view attr) const;
  // The entry of attribute `attr` for variable `v`; nullopt if none.
  std::optional<AttrValue> var_attr(const Variable& v, std::string_view attr) const;

 private:
  struct Layout;
  Status decode();
  static Result<CdfFile> parse_owned(std::vector<uint8_t, UninitAllocator<uint8_t>> bytes, std::string name);
  std::string name_;
  std::vector<uint8_t, UninitAllocator<uint8_t>> bytes_;
  int version_ = 3;
  bool big_endian_ = false, row_major_ = true, compressed_file_ = false;
  std::vector<Variable> vars_;
  std::vector<Attribute> attrs_;
  std::vector<int32_t> r_dims_;
};

// Returns true iff `head` (the first 8 bytes or more) starts like a CDF file.
bool looks_like_cdf(std::span<const uint8_t> head);
// Returns true iff the file at `path` starts like a CDF file (false if unreadable).
bool file_looks_like_cdf(const std::string& path);

}  // namespace fgmcal::cdf
