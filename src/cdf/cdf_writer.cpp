// CdfWriter: the record layouts of CDF.md s.5, written in the order "What W
// writes" describes, except that values come first (streamed) and the
// descriptors after them; readers follow offsets, not order.
#include "fgmcal/cdf_writer.h"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>

#include "details/cdf_put.h"
#include "details/cdf_writer_state.h"

namespace fgmcal::cdf {

namespace details {
std::vector<uint8_t> pad_value(Type t, int32_t num_elems) {
  std::vector<uint8_t> p(type_size(static_cast<int32_t>(t)) * static_cast<size_t>(num_elems));
  auto put = [&](auto v) { std::memcpy(p.data(), &v, sizeof v); };
  switch (t) {
    case Type::kReal8:
    case Type::kDouble:
    case Type::kEpoch:
      put(-1.0e30);
      break;
    case Type::kReal4:
    case Type::kFloat:
      put(-1.0e30f);
      break;
    case Type::kTimeTt2000:
    case Type::kInt8:
      put(std::numeric_limits<int64_t>::min() + 1);
      break;
    case Type::kInt4:
      put(int32_t{-2147483647});
      break;
    case Type::kUint4:
      put(uint32_t{4294967294u});
      break;
    case Type::kInt2:
      put(int16_t{-32767});
      break;
    case Type::kUint2:
      put(uint16_t{65534});
      break;
    case Type::kInt1:
      put(int8_t{-127});
      break;
    case Type::kUint1:
    case Type::kByte:
      put(uint8_t{254});
      break;
    case Type::kChar:
    case Type::kUchar:
      std::fill(p.begin(), p.end(), ' ');
      break;
    default:
      break;
  }
  return p;
}
}  // namespace details

namespace {

using details::RecordBuilder;
constexpr uint64_t kCdrSize = 312, kGdrAt = 320, kGdrSize = 84;

// A gzip (RFC 1952) stream of `n` bytes at level `level`.
bool gzip(const uint8_t* in, size_t n, int level, std::vector<uint8_t>* out) {
  z_stream z{};
  if (deflateInit2(&z, level, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY) != Z_OK) return false;
  out->resize(deflateBound(&z, static_cast<uLong>(n)) + 32);
  z.next_in = const_cast<Bytef*>(in);
  z.avail_in = static_cast<uInt>(n);
  z.next_out = out->data();
  z.avail_out = static_cast<uInt>(out->size());
  const int rc = deflate(&z, Z_FINISH);
  out->resize(z.total_out);
  deflateEnd(&z);
  return rc == Z_STREAM_END;
}

}  // namespace

Result<std::unique_ptr<CdfWriter>> CdfWriter::create(const std::string& path, Options options) {
  std::unique_ptr<CdfWriter> w(new CdfWriter());
  w->path_ = path;
  w->part_ = path + ".part";
  w->options_ = options;
  w->file_ = std::fopen(w->part_.c_str(), "wb");
  if (!w->file_) return Status::io_error(w->part_ + ": cannot create: " + std::strerror(errno));
  // Magic, CDR and a GDR to be patched by close().
  std::vector<uint8_t> cdr_bytes;
  RecordBuilder cdr(cdr_bytes, kCdrSize, 1);
  cdr.i64(static_cast<int64_t>(kGdrAt));
  for (int32_t v : {3, 9, 6, 3, 0, 0, 0, 2, -1}) cdr.i32(v);  // version, release, encoding IBMPC, flags, ...
  cdr.name("\nCommon Data Format (CDF)\nwritten by fgmcal\n");
  // Sized once and copied into (GCC 12 at -O2 under TSan warns, wrongly, on an insert here).
  static constexpr uint8_t kMagic[8] = {0xCD, 0xF3, 0x00, 0x01, 0x00, 0x00, 0xFF, 0xFF};
  std::vector<uint8_t> head(kGdrAt + kGdrSize, 0);
  std::memcpy(head.data(), kMagic, sizeof kMagic);
  std::memcpy(head.data() + sizeof kMagic, cdr_bytes.data(), std::min<size_t>(cdr_bytes.size(), kCdrSize));
  uint64_t at = 0;
  if (Status st = w->append_bytes(head, &at); !st.is_ok()) return st;
  return w;
}

CdfWriter::~CdfWriter() {
  if (file_) {
    std::fclose(file_);
    std::remove(part_.c_str());
  }
}

int CdfWriter::add_variable(const std::string& name, Type type, std::vector<int32_t> dims, bool record_varying,
                            int32_t num_elems) {
  auto v = std::make_unique<Var>();
  v->name = name;
  v->type = type;
  v->dims = std::move(dims);
  v->record_varying = record_varying;
  v->num_elems = num_elems;
  v->rec_bytes = type_size(static_cast<int32_t>(type)) * static_cast<uint64_t>(num_elems);
  for (int32_t d : v->dims) v->rec_bytes *= static_cast<uint64_t>(d);
  vars_.push_back(std::move(v));
  return static_cast<int>(vars_.size() - 1);
}

void CdfWriter::global_attribute(const std::string& name, std::vector<AttrValue> entries) {
  auto a = std::make_unique<Attr>();
  a->name = name;
  a->global = true;
  a->g_entries = std::move(entries);
  attrs_.push_back(std::move(a));
}

void CdfWriter::variable_attribute(const std::string& attr, int var, AttrValue value) {
  for (auto& a : attrs_) {
    if (!a->global && a->name == attr) {
      a->z_entries.emplace_back(var, std::move(value));
      return;
    }
  }
  auto a = std::make_unique<Attr>();
  a->name = attr;
  a->global = false;
  a->z_entries.emplace_back(var, std::move(value));
  attrs_.push_back(std::move(a));
}

Status CdfWriter::append_bytes(const std::vector<uint8_t>& bytes, uint64_t* offset) {
  if (failed_) return Status::io_error(part_ + ": an earlier write failed");
  *offset = end_;
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    failed_ = true;
    return Status::io_error(part_ + ": write failed: " + std::strerror(errno));
  }
  end_ += bytes.size();
  return Status::ok();
}

Status CdfWriter::write_at(uint64_t offset, const std::vector<uint8_t>& bytes) {
  if (std::fseek(file_, static_cast<long>(offset), SEEK_SET) != 0 ||
      std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size() || std::fseek(file_, 0, SEEK_END) != 0) {
    failed_ = true;
    return Status::io_error(part_ + ": write failed: " + std::strerror(errno));
  }
  return Status::ok();
}

Status CdfWriter::append(int var, const void* records, size_t n) {
  Var& v = *vars_[static_cast<size_t>(var)];
  const auto* p = static_cast<const uint8_t*>(records);
  v.pending.insert(v.pending.end(), p, p + n * v.rec_bytes);
  v.records += static_cast<int64_t>(n);
  if (v.pending.size() >= kBlockBytes) return flush(v);
  return Status::ok();
}

// The pending records as one VVR (or CVVR), indexed by the variable's blocks.
Status CdfWriter::flush(Var& v) {
  if (v.pending.empty()) return Status::ok();
  const auto nrec = static_cast<int64_t>(v.pending.size() / v.rec_bytes);
  const auto first = static_cast<int32_t>(v.records - nrec);
  std::vector<uint8_t> rec;
  if (options_.gzip_level > 0) {
    std::vector<uint8_t> z;
    if (!gzip(v.pending.data(), v.pending.size(), options_.gzip_level, &z))
      return Status::io_error(part_ + ": " + v.name + ": gzip failed");
    RecordBuilder r(rec, 24 + z.size(), 13);
    r.i32(0);
    r.i64(static_cast<int64_t>(z.size()));
    r.raw(z.data(), z.size());
  } else {
    RecordBuilder r(rec, 12 + v.pending.size(), 7);
    r.raw(v.pending.data(), v.pending.size());
  }
  uint64_t at = 0;
  if (Status st = append_bytes(rec, &at); !st.is_ok()) return st;
  v.blocks.push_back({first, first + static_cast<int32_t>(nrec) - 1, at});
  v.pending.clear();
  return Status::ok();
}

AttrValue CdfWriter::text(const std::string& s) {
  AttrValue v{static_cast<int32_t>(Type::kChar), static_cast<int32_t>(s.size()), {s.begin(), s.end()}};
  if (s.empty()) v = {static_cast<int32_t>(Type::kChar), 1, {0}};  // as cdflib writes "": one NUL
  return v;
}
AttrValue CdfWriter::doubles(const std::vector<double>& d) {
  AttrValue v{static_cast<int32_t>(Type::kDouble), static_cast<int32_t>(d.size()), {}};
  v.bytes.resize(d.size() * 8);
  std::memcpy(v.bytes.data(), d.data(), v.bytes.size());
  return v;
}
AttrValue CdfWriter::int32s(const std::vector<int32_t>& d) {
  AttrValue v{static_cast<int32_t>(Type::kInt4), static_cast<int32_t>(d.size()), {}};
  v.bytes.resize(d.size() * 4);
  std::memcpy(v.bytes.data(), d.data(), v.bytes.size());
  return v;
}
AttrValue CdfWriter::tt2000(int64_t t) {
  AttrValue v{static_cast<int32_t>(Type::kTimeTt2000), 1, std::vector<uint8_t>(8)};
  std::memcpy(v.bytes.data(), &t, 8);
  return v;
}

}  // namespace fgmcal::cdf
