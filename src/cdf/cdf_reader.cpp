// CdfFile's structure: the magic, the CDR, the GDR, the variable and
// attribute chains (CDF.md s.5). The values are read in cdf_values.cpp.
#include <sys/stat.h>
#include <zlib.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "details/cdf_bytes.h"
#include "details/cdf_inflate.h"
#include "fgmcal/cdf.h"

namespace fgmcal::cdf {

using details::RecordCursor;

namespace {

// Encodings (CDF.md s.5 "Encoding"): which are big-endian, which little.
std::optional<bool> encoding_is_big(int32_t e) {
  switch (e) {
    case 1:
    case 2:
    case 5:
    case 7:
    case 9:
    case 11:
    case 12:
    case 18:
      return true;
    case 4:
    case 6:
    case 13:
    case 16:
    case 17:
      return false;
    default:
      return std::nullopt;  // 3, 14, 15: VAX/DEC floating point, not read
  }
}

}  // namespace

bool looks_like_cdf(std::span<const uint8_t> h) {
  if (h.size() < 8) return false;
  const uint32_t m = details::load_be32(h.data());
  return m == 0xCDF30001u || m == 0xCDF26002u || m == 0x0000FFFFu;
}

bool file_looks_like_cdf(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  uint8_t head[8] = {};
  const size_t n = std::fread(head, 1, sizeof head, f);
  std::fclose(f);
  return looks_like_cdf(std::span<const uint8_t>(head, n));
}

Result<CdfFile> CdfFile::open(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Status::io_error(path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  // One read into a buffer of the file's size (a daily FGH file is ~100 MB).
  std::vector<uint8_t, UninitAllocator<uint8_t>> bytes;
  if (fstat(fileno(f), &st) == 0 && st.st_size > 0) bytes.resize(static_cast<size_t>(st.st_size));
  size_t got = bytes.empty() ? 0 : std::fread(bytes.data(), 1, bytes.size(), f);
  bytes.resize(got);
  uint8_t buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) bytes.insert(bytes.end(), buf, buf + n);  // grew meanwhile
  const bool bad = std::ferror(f) != 0;
  std::fclose(f);
  if (bad) return Status::io_error(path + ": read failed: " + std::strerror(errno));
  return parse_owned(std::move(bytes), path);
}

Result<CdfFile> CdfFile::parse(std::vector<uint8_t> bytes, std::string name) {
  return parse_owned({bytes.begin(), bytes.end()}, std::move(name));
}

Result<CdfFile> CdfFile::parse_owned(std::vector<uint8_t, UninitAllocator<uint8_t>> bytes, std::string name) {
  CdfFile f;
  f.name_ = std::move(name);
  f.bytes_ = std::move(bytes);
  if (Status st = f.decode(); !st.is_ok()) return st;
  return f;
}

// The steps of decode(), each on the (possibly inflated) file bytes.
struct CdfFile::Layout {
  CdfFile& f;
  bool pre26 = false;  // magic 0000FFFF
  bool v3() const { return f.version_ == 3; }
  Status error(const std::string& what) const { return Status::parse_error(f.name_ + ": " + what); }

  // Whole-file GZIP: the CCR at 8 holds the file from byte 8 on (CDF.md s.5 "CCR").
  Status inflate_file() {
    RecordCursor ccr(f.bytes_, 8, v3());
    if (!ccr.ok()) return error("compressed file: " + ccr.why());
    if (ccr.type() != details::kCcr) return error("compressed file without a CCR at byte 8");
    const uint64_t cpr_at = ccr.off();
    const uint64_t usize = ccr.off();
    ccr.i32();  // rfuA
    RecordCursor cpr(f.bytes_, cpr_at, v3());
    if (!cpr.ok() || cpr.type() != details::kCpr) return error("compressed file: no CPR at " + std::to_string(cpr_at));
    if (const int32_t ct = cpr.i32(); ct != 5)
      return error("compressed file: compression type " + std::to_string(ct) + " not supported (only GZIP, 5)");
    const uint64_t csize = ccr.remaining();
    const uint8_t* data = ccr.bytes(csize);
    if (!ccr.ok()) return error("compressed file: " + ccr.why());
    if (usize > details::max_inflated(csize) || usize > kMaxValueBytes * 4)
      return error("compressed file claims " + std::to_string(usize) + " bytes from " + std::to_string(csize));
    std::vector<uint8_t, UninitAllocator<uint8_t>> plain(8 + usize);
    std::memcpy(plain.data(), f.bytes_.data(), 4);
    const uint8_t plain_marker[4] = {0, 0, 0xFF, 0xFF};
    std::memcpy(plain.data() + 4, plain_marker, 4);
    if (std::string why; !details::gunzip(data, csize, plain.data() + 8, usize, &why))
      return error("compressed file: " + why);
    f.bytes_ = std::move(plain);
    f.compressed_file_ = true;
    return Status::ok();
  }

  Status magic() {
    if (f.bytes_.size() < 8) return error("not a CDF file: " + std::to_string(f.bytes_.size()) + " bytes");
    const uint32_t m1 = details::load_be32(f.bytes_.data()), m2 = details::load_be32(f.bytes_.data() + 4);
    if (m1 == 0xCDF30001u) {
      f.version_ = 3;
    } else if (m1 == 0xCDF26002u) {
      f.version_ = 2;
    } else if (m1 == 0x0000FFFFu) {
      // Before 2.6 (CDF.md s.1 "Magic"). 2.5 has the records of 2.6 for all
      // this reader decodes (as cdflib reads it), so it is read as 2.6; the
      // CDR's release tells 2.5 from older, which cdr() refuses: their VDR
      // holds 128 more bytes before NumElems (cdflib's _read_vdr2).
      f.version_ = 2;
      pre26 = true;
    } else {
      char hex[16];
      std::snprintf(hex, sizeof hex, "%08X", m1);
      return error(std::string("not a CDF file (magic ") + hex + ")");
    }
    if (m2 == 0xCCCC0001u) return inflate_file();
    if (m2 != 0x0000FFFFu) return error("unknown second magic word");
    return Status::ok();
  }

  Status cdr(uint64_t* gdr) {
    RecordCursor c(f.bytes_, 8, v3());
    if (!c.ok()) return error("CDR: " + c.why());
    if (c.type() != details::kCdr) return error("no CDR at byte 8 (record type " + std::to_string(c.type()) + ")");
    *gdr = c.off();
    const int32_t version = c.i32(), release = c.i32();
    const int32_t enc = c.i32();
    const int32_t flags = c.i32();
    if (!c.ok()) return error("CDR: " + c.why());
    if (pre26 && (version != 2 || release < 5))
      return error("a CDF " + std::to_string(version) + "." + std::to_string(release) +
                   " (magic 0000FFFF, before 2.5): not supported");
    const auto big = encoding_is_big(enc);
    if (!big) return error("encoding " + std::to_string(enc) + " (VAX/DEC or unknown) not supported");
    f.big_endian_ = *big;
    f.row_major_ = (flags & 1) != 0;
    if ((flags & 2) == 0) return error("a multi-file CDF (CDR flags bit 1 clear): not supported");
    return Status::ok();
  }

  Status vdr(uint64_t at, bool z, Variable* v) {
    RecordCursor c(f.bytes_, at, v3());
    if (!c.ok()) return error("variable descriptor: " + c.why());
    if (c.type() != (z ? details::kZvdr : details::kRvdr))
      return error("record at " + std::to_string(at) + " is not a " + (z ? "zVDR" : "rVDR"));
    v->vdr = at;
    v->z = z;
    c.off();  // next, read by the caller
    v->type = c.i32();
    v->records = static_cast<int64_t>(c.i32()) + 1;
    c.off();
    c.off();  // VXR head and tail: cdf_values.cpp
    const int32_t flags = c.i32();
    for (int i = 0; i < 4; ++i) c.i32();  // SRecords, rfuB, rfuC, rfuF
    v->num_elems = c.i32();
    v->num = c.i32();
    c.off();  // CPR
    c.i32();  // blocking factor
    v->name = c.name();
    v->record_varying = (flags & 1) != 0;
    std::vector<int32_t> sizes = f.r_dims_;
    if (z) {
      const int32_t nd = c.i32();
      if (nd < 0 || nd > 10) return error(v->name + ": " + std::to_string(nd) + " dimensions");
      sizes.resize(static_cast<size_t>(nd));
      for (auto& s : sizes) s = c.i32();
    }
    for (int32_t s : sizes) {
      const int32_t vary = c.i32();
      if (s <= 0) return error(v->name + ": dimension size " + std::to_string(s));
      if (vary != 0) v->dims.push_back(s);
    }
    if (!c.ok()) return error(v->name.empty() ? c.why() : v->name + ": " + c.why());
    if (type_size(v->type) == 0) return error(v->name + ": unknown data type " + std::to_string(v->type));
    if (v->num_elems <= 0 || (v->num_elems != 1 && v->type != 51 && v->type != 52))
      return error(v->name + ": " + std::to_string(v->num_elems) + " elements per value");
    if (v->records < 0) return error(v->name + ": MaxRec below -1");
    // Column-major with 2+ varying dimensions is refused by read(), so the
    // file's other variables stay readable.
    return Status::ok();
  }

  Status variables(uint64_t head, int32_t count, bool z) {
    uint64_t at = head;
    for (int32_t i = 0; i < count; ++i) {
      if (static_cast<size_t>(i) >= details::kMaxChain) return error("variable chain too long");
      Variable v;
      if (Status st = vdr(at, z, &v); !st.is_ok()) return st;
      f.vars_.push_back(std::move(v));
      RecordCursor c(f.bytes_, at, v3());
      at = c.off();
    }
    return Status::ok();
  }

  Status entries(uint64_t head, int32_t count, int32_t max_entry, const std::string& attr,
                 std::vector<std::optional<AttrValue>>* out) {
    // Each entry is a record of at least 16 bytes, and so is each variable an
    // entry number can name: counts beyond what the file holds are refused
    // before the entries are sized by them (a looping chain of attributes
    // claiming 2^20 entries each ran out of memory under the fuzzer).
    const uint64_t most = f.bytes_.size() / 16;
    if (count < 0 || max_entry < -1 || max_entry >= (1 << 20) || static_cast<uint64_t>(count) > most ||
        static_cast<uint64_t>(max_entry + 1) > most)
      return error(attr + ": entry counts out of range");
    out->resize(static_cast<size_t>(max_entry + 1));
    uint64_t at = head;
    for (int32_t i = 0; i < count; ++i) {
      RecordCursor c(f.bytes_, at, v3());
      if (!c.ok()) return error(attr + ": entry: " + c.why());
      if (c.type() != details::kAgredr && c.type() != details::kAzedr)
        return error(attr + ": record at " + std::to_string(at) + " is not an attribute entry");
      at = c.off();
      c.i32();  // attribute number
      AttrValue v;
      v.type = c.i32();
      const int32_t num = c.i32();
      v.num_elems = c.i32();
      for (int k = 0; k < 5; ++k) c.i32();
      const size_t w = type_size(v.type);
      if (w == 0 || v.num_elems < 0) return error(attr + ": entry " + std::to_string(num) + ": bad type or count");
      const uint64_t n = w * static_cast<uint64_t>(v.num_elems);
      const uint8_t* p = c.bytes(n);
      if (!c.ok()) return error(attr + ": entry " + std::to_string(num) + ": " + c.why());
      v.bytes.assign(p, p + n);
      if (f.big_endian_ && v.type != 32) details::swap_elements(v.bytes.data(), v.bytes.size(), w);
      if (f.big_endian_ && v.type == 32) details::swap_elements(v.bytes.data(), v.bytes.size(), 8);
      if (num < 0 || num > max_entry) return error(attr + ": entry number " + std::to_string(num) + " beyond MAXEntry");
      (*out)[static_cast<size_t>(num)] = std::move(v);
    }
    return Status::ok();
  }

  Status attributes(uint64_t head, int32_t count) {
    // An attribute record holds at least its 64-byte name (v2.6; 256 in v3).
    if (count < 0 || static_cast<uint64_t>(count) > f.bytes_.size() / 64)
      return error(std::to_string(count) + " attributes, more than the file holds");
    uint64_t at = head;
    for (int32_t i = 0; i < count; ++i) {
      RecordCursor c(f.bytes_, at, v3());
      if (!c.ok()) return error("attribute: " + c.why());
      if (c.type() != details::kAdr) return error("record at " + std::to_string(at) + " is not an ADR");
      Attribute a;
      at = c.off();
      const uint64_t gr_head = c.off();
      a.global = (c.i32() & 1) != 0;  // scope: 1 global, 2 variable (3, 4 "assumed")
      a.num = c.i32();
      const int32_t ngr = c.i32(), maxgr = c.i32();
      c.i32();
      const uint64_t z_head = c.off();
      const int32_t nz = c.i32(), maxz = c.i32();
      c.i32();
      a.name = c.name();
      if (!c.ok()) return error("attribute: " + c.why());
      if (Status st = entries(gr_head, ngr, maxgr, a.name, &a.entries); !st.is_ok()) return st;
      if (Status st = entries(z_head, nz, maxz, a.name, &a.z_entries); !st.is_ok()) return st;
      f.attrs_.push_back(std::move(a));
    }
    return Status::ok();
  }

  Status gdr(uint64_t at) {
    RecordCursor c(f.bytes_, at, v3());
    if (!c.ok()) return error("GDR: " + c.why());
    if (c.type() != details::kGdr) return error("no GDR at " + std::to_string(at));
    const uint64_t r_head = c.off(), z_head = c.off(), a_head = c.off();
    c.off();  // eof
    const int32_t nr = c.i32(), nattr = c.i32();
    c.i32();  // rMaxRec
    const int32_t rdims = c.i32(), nz = c.i32();
    c.off();  // UIR head
    for (int i = 0; i < 3; ++i) c.i32();
    if (rdims < 0 || rdims > 10) return error("GDR: " + std::to_string(rdims) + " rVariable dimensions");
    for (int32_t i = 0; i < rdims; ++i) f.r_dims_.push_back(c.i32());
    if (!c.ok()) return error("GDR: " + c.why());
    if (nr < 0 || nz < 0 || nattr < 0) return error("GDR: negative counts");
    if (Status st = variables(r_head, nr, false); !st.is_ok()) return st;
    if (Status st = variables(z_head, nz, true); !st.is_ok()) return st;
    return attributes(a_head, nattr);
  }
};

Status CdfFile::decode() {
  Layout l{*this};
  if (Status st = l.magic(); !st.is_ok()) return st;
  uint64_t gdr = 0;
  if (Status st = l.cdr(&gdr); !st.is_ok()) return st;
  return l.gdr(gdr);
}

const Variable* CdfFile::find(std::string_view n) const {
  for (const Variable& v : vars_)
    if (v.name == n) return &v;
  return nullptr;
}

std::optional<std::string> CdfFile::global_text(std::string_view attr) const {
  for (const Attribute& a : attrs_) {
    if (a.name != attr || !a.global) continue;
    for (const auto& e : a.entries)
      if (e) return e->text();
  }
  return std::nullopt;
}

std::optional<AttrValue> CdfFile::var_attr(const Variable& v, std::string_view attr) const {
  for (const Attribute& a : attrs_) {
    if (a.name != attr) continue;
    const auto& list = v.z ? a.z_entries : a.entries;
    if (v.num >= 0 && static_cast<size_t>(v.num) < list.size() && list[static_cast<size_t>(v.num)])
      return list[static_cast<size_t>(v.num)];
  }
  return std::nullopt;
}

}  // namespace fgmcal::cdf
