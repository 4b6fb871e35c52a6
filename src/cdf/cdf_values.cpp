// CdfFile::read: a variable's records from its VXR tree (VVRs, CVVRs,
// nested VXRs), pads and sparse records, in host byte order (CDF.md s.5
// "Locating values").
#include <sys/mman.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>
#include <vector>

#include "details/cdf_bytes.h"
#include "details/cdf_inflate.h"
#include "fgmcal/cdf.h"

namespace fgmcal::cdf {

using details::RecordCursor;

namespace {

constexpr int kMaxVxrDepth = 8;

struct ValueReader {
  std::span<const uint8_t> file;
  bool v3;
  const Variable& v;
  const std::string& where;  // "<file>: <variable>"
  uint64_t rec_bytes;
  uint64_t nrec;
  std::vector<uint8_t, UninitAllocator<uint8_t>>& out;
  std::vector<uint8_t>& have;  // 1 per record given by the file
  size_t links = 0;
  bool compressed_ok = true;  // the variable's CPR says GZIP (or there is none)

  Status error(const std::string& what) const { return Status::parse_error(where + ": " + what); }

  Status block(uint64_t first, uint64_t last, uint64_t at, int depth) {
    RecordCursor c(file, at, v3);
    if (!c.ok()) return error(c.why());
    if (c.type() == details::kVxr) return vxr_chain(at, depth + 1);
    if (last < first) return error("index entry with last record " + std::to_string(last) + " before its first");
    if (first >= nrec) return Status::ok();  // records past MaxRec: not part of the variable
    const uint64_t count = last - first + 1;
    const uint64_t used = (last < nrec ? last + 1 : nrec) - first;
    if (count > kMaxValueBytes / (rec_bytes ? rec_bytes : 1))
      return error("index entry of " + std::to_string(count) + " records");
    uint8_t* dst = out.data() + first * rec_bytes;
    if (c.type() == details::kVvr) {
      const uint8_t* p = c.bytes(count * rec_bytes);
      if (!p)
        return error("values record at " + std::to_string(at) + " holds fewer than its " + std::to_string(count) +
                     " records");
      std::memcpy(dst, p, used * rec_bytes);
    } else if (c.type() == details::kCvvr) {
      if (!compressed_ok) return error("compressed values, but the variable's compression is not GZIP");
      c.i32();  // rfuA
      const uint64_t csize = c.off();
      const uint8_t* p = c.bytes(csize);
      if (!p) return error("compressed values record at " + std::to_string(at) + ": " + c.why());
      const uint64_t want = count * rec_bytes;
      if (want > details::max_inflated(csize))
        return error("compressed values record at " + std::to_string(at) + " claims too much");
      std::string why;
      if (used == count) {
        if (!details::gunzip(p, csize, dst, want, &why))
          return error("records " + std::to_string(first) + "..: " + why);
      } else {
        std::vector<uint8_t> tmp(want);
        if (!details::gunzip(p, csize, tmp.data(), want, &why))
          return error("records " + std::to_string(first) + "..: " + why);
        std::memcpy(dst, tmp.data(), used * rec_bytes);
      }
    } else {
      return error("index entry points at a record of type " + std::to_string(c.type()));
    }
    std::memset(have.data() + first, 1, used);
    return Status::ok();
  }

  Status vxr_chain(uint64_t at, int depth) {
    if (depth > kMaxVxrDepth) return error("index records nested deeper than " + std::to_string(kMaxVxrDepth));
    while (at != 0) {
      if (++links > details::kMaxChain) return error("index chain too long");
      RecordCursor c(file, at, v3);
      if (!c.ok()) return error("index record: " + c.why());
      if (c.type() != details::kVxr) return error("record at " + std::to_string(at) + " is not an index record (VXR)");
      const uint64_t next = c.off();
      const int32_t n = c.i32(), used = c.i32();
      if (n < 0 || used < 0 || used > n) return error("index record at " + std::to_string(at) + ": bad entry counts");
      const uint64_t fields = c.position();
      const uint64_t off_w = v3 ? 8 : 4;
      // The entries must fit in the record before anything is sized by them.
      if (static_cast<uint64_t>(n) * (8 + off_w) > c.remaining())
        return error("index record at " + std::to_string(at) + " claims " + std::to_string(n) +
                     " entries, more than it holds");
      std::vector<int32_t> first(static_cast<size_t>(used)), last(static_cast<size_t>(used));
      std::vector<uint64_t> where_at(static_cast<size_t>(used));
      for (int32_t i = 0; i < used; ++i) {
        c.seek(fields + 4 * static_cast<uint64_t>(i));
        first[static_cast<size_t>(i)] = c.i32();
        c.seek(fields + 4 * static_cast<uint64_t>(n) + 4 * static_cast<uint64_t>(i));
        last[static_cast<size_t>(i)] = c.i32();
        c.seek(fields + 8 * static_cast<uint64_t>(n) + off_w * static_cast<uint64_t>(i));
        where_at[static_cast<size_t>(i)] = c.off();
      }
      if (!c.ok()) return error("index record: " + c.why());
      for (size_t i = 0; i < first.size(); ++i) {
        if (first[i] < 0 || last[i] < 0) return error("index entry with a negative record number");
        if (Status st = block(static_cast<uint64_t>(first[i]), static_cast<uint64_t>(last[i]), where_at[i], depth);
            !st.is_ok())
          return st;
      }
      at = next;
    }
    return Status::ok();
  }
};

}  // namespace

void* allocate_values(size_t bytes) {
  constexpr size_t kHuge = size_t{2} << 20;
  void* p = nullptr;
  if (bytes >= 2 * kHuge) {
    if (posix_memalign(&p, kHuge, bytes) != 0) throw std::bad_alloc();
    madvise(p, bytes, MADV_HUGEPAGE);  // advice only: an error leaves normal pages
    return p;
  }
  p = std::malloc(bytes ? bytes : 1);
  if (!p) throw std::bad_alloc();
  return p;
}

void free_values(void* p) noexcept {
  std::free(p);
}

size_t Values::elements() const {
  const size_t w = var ? type_size(var->type) : 0;
  return w ? bytes.size() / w : 0;
}

double Values::as_double(size_t k) const {
  const uint8_t* p = bytes.data() + k * type_size(var->type);
  switch (var->type) {
    case 1:
      return static_cast<int8_t>(*p);
    case 11:
    case 41:
      return *p;
    case 2: {
      int16_t x;
      std::memcpy(&x, p, 2);
      return x;
    }
    case 12: {
      uint16_t x;
      std::memcpy(&x, p, 2);
      return x;
    }
    case 4: {
      int32_t x;
      std::memcpy(&x, p, 4);
      return x;
    }
    case 14: {
      uint32_t x;
      std::memcpy(&x, p, 4);
      return x;
    }
    case 8:
    case 33: {
      int64_t x;
      std::memcpy(&x, p, 8);
      return static_cast<double>(x);
    }
    case 21:
    case 44: {
      float x;
      std::memcpy(&x, p, 4);
      return x;
    }
    case 22:
    case 45:
    case 31: {
      double x;
      std::memcpy(&x, p, 8);
      return x;
    }
    default:
      return 0.0;
  }
}

int64_t Values::as_int64(size_t k) const {
  const uint8_t* p = bytes.data() + k * type_size(var->type);
  switch (var->type) {
    case 8:
    case 33: {
      int64_t x;
      std::memcpy(&x, p, 8);
      return x;
    }
    default:
      return static_cast<int64_t>(as_double(k));
  }
}

Result<Values> CdfFile::read(const Variable& v) const {
  const std::string where = name_ + ": " + v.name;
  // Column-major values of 2+ varying dimensions would need a transpose to
  // the row-major Values promise; refused here, not at open, so that one such
  // variable leaves the rest of its file readable (as the CPR check below).
  if (!row_major_ && v.dims.size() > 1)
    return Status::parse_error(where + ": column-major with " + std::to_string(v.dims.size()) +
                               " varying dimensions: not supported");
  const bool v3 = version_ == 3;
  RecordCursor c(bytes_, v.vdr, v3);
  c.off();
  c.i32();
  c.i32();
  const uint64_t vxr_head = c.off();
  c.off();
  const int32_t flags = c.i32();
  const int32_t sparse = c.i32();
  for (int i = 0; i < 5; ++i) c.i32();  // rfuB, rfuC, rfuF, NumElems, Num
  const uint64_t cpr_at = c.off();
  c.i32();
  c.name();
  // Past the dimensions to the pad value.
  const size_t ndims = v.z ? static_cast<size_t>(c.i32()) : r_dims_.size();
  for (size_t i = 0; i < 2 * ndims - (v.z ? 0 : ndims); ++i) c.i32();
  if (!c.ok()) return Status::parse_error(where + ": " + c.why());
  const uint64_t rec_bytes = v.record_bytes();
  const uint64_t nrec = v.record_varying ? static_cast<uint64_t>(v.records) : (v.records > 0 ? 1 : 0);
  // What the file can hold: its own bytes when stored plainly and not
  // sparse, at most the deflate ratio when compressed or padded, and never
  // more than kMaxValueBytes. Checked before allocating.
  const uint64_t plain_limit = (flags & 4) || sparse != 0 ? details::max_inflated(bytes_.size()) : bytes_.size();
  const uint64_t limit = std::min<uint64_t>(kMaxValueBytes, plain_limit);
  if (rec_bytes == 0 || nrec > limit / rec_bytes)
    return Status::parse_error(where + ": " + std::to_string(nrec) + " records of " + std::to_string(rec_bytes) +
                               " bytes: more than the file can hold");
  Values out;
  out.var = &v;
  // Uninitialised: every record is then copied from the file or filled
  // below (pad, previous), or the read fails (SRecords 0 with a gap).
  out.bytes.resize(nrec * rec_bytes);
  // One record of the pad value (the file's encoding), zeros without one.
  std::vector<uint8_t> pad_record(rec_bytes, 0);
  if (flags & 2) {
    const uint64_t pad_bytes = type_size(v.type) * static_cast<uint64_t>(v.num_elems);
    if (const uint8_t* pad = c.bytes(pad_bytes); pad && pad_bytes)
      for (uint64_t r = 0; r + pad_bytes <= rec_bytes; r += pad_bytes)
        std::memcpy(pad_record.data() + r, pad, pad_bytes);
  }
  std::vector<uint8_t> have(nrec, 0);
  ValueReader rd{bytes_, v3, v, where, rec_bytes, nrec, out.bytes, have};
  if (flags & 4) {  // compressed: the CPR names the method
    RecordCursor cpr(bytes_, cpr_at, v3);
    if (!cpr.ok() || cpr.type() != details::kCpr)
      return Status::parse_error(where + ": compressed, but no compression record at " + std::to_string(cpr_at));
    const int32_t ct = cpr.i32();
    if (ct != 5)
      return Status::parse_error(where + ": compression type " + std::to_string(ct) + " not supported (only GZIP, 5)");
  }
  if (Status st = rd.vxr_chain(vxr_head, 0); !st.is_ok()) return st;
  for (uint64_t r = 0; r < nrec; ++r) {
    if (have[r]) continue;
    if (sparse == 0)
      return Status::parse_error(where + ": record " + std::to_string(r) + " of " + std::to_string(nrec) +
                                 " is missing from the file");
    // "previous" (2): the record before, the pad if none; "pad" (1): the pad.
    const uint8_t* from = sparse == 2 && r > 0 ? out.bytes.data() + (r - 1) * rec_bytes : pad_record.data();
    std::memcpy(out.bytes.data() + r * rec_bytes, from, rec_bytes);
  }
  if (big_endian_) details::swap_elements(out.bytes.data(), out.bytes.size(), v.type == 32 ? 8 : type_size(v.type));
  return out;
}

std::optional<std::string> AttrValue::text() const {
  if (type != 51 && type != 52) return std::nullopt;
  size_t n = bytes.size();
  while (n > 0 && bytes[n - 1] == 0) --n;
  return std::string(reinterpret_cast<const char*>(bytes.data()), n);
}

std::optional<double> AttrValue::number(size_t i) const {
  if (type == 51 || type == 52 || type == 32 || type_size(type) == 0) return std::nullopt;
  Variable shape;
  shape.type = type;
  Values v;
  v.var = &shape;
  v.bytes.assign(bytes.begin(), bytes.end());
  if (i >= v.elements()) return std::nullopt;
  return v.as_double(i);
}

}  // namespace fgmcal::cdf
