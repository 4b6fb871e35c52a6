// CdfWriter::close: the descriptors written after the values (CDF.md s.5
// table): a CPR and a VXR per variable, the zVDRs chained from the GDR, the
// ADRs each followed by its entries; then the GDR at 320 is patched.
#include <cerrno>
#include <cstring>

#include "details/cdf_put.h"
#include "details/cdf_writer_state.h"
#include "fgmcal/cdf_writer.h"
#include "fgmcal/tt2000.h"

namespace fgmcal::cdf {

namespace {

using details::RecordBuilder;

constexpr uint64_t kAdrSize = 324, kAedrHead = 56;

}  // namespace

// The descriptor area being built at file offset `base`.
struct Descriptors {
  uint64_t base;
  std::vector<uint8_t> d;
  uint64_t here() const { return base + d.size(); }
};

Status CdfWriter::close() {
  for (auto& v : vars_)
    if (Status st = flush(*v); !st.is_ok()) return st;
  Descriptors area{end_, {}};
  const size_t nv = vars_.size();
  std::vector<int64_t> cpr_at(nv, -1), vxr_at(nv, 0);
  write_indexes(area, &cpr_at, &vxr_at);
  const uint64_t vdr0 = nv ? area.here() : 0;
  write_vdrs(area, cpr_at, vxr_at);
  const uint64_t adr0 = attrs_.empty() ? 0 : area.here();
  write_attributes(area);
  uint64_t ignored = 0;
  if (Status st = append_bytes(area.d, &ignored); !st.is_ok()) return st;
  if (Status st = patch_gdr(vdr0, adr0); !st.is_ok()) return st;
  return finish_file();
}

void CdfWriter::write_indexes(Descriptors& area, std::vector<int64_t>* cpr_at, std::vector<int64_t>* vxr_at) const {
  std::vector<uint8_t>& d = area.d;
  const auto here = [&] { return area.here(); };
  for (size_t i = 0; i < vars_.size(); ++i) {
    const Var& v = *vars_[i];
    if (options_.gzip_level > 0) {
      (*cpr_at)[i] = static_cast<int64_t>(here());
      RecordBuilder r(d, 28, 11);
      for (int32_t x : {5, 0, 1, options_.gzip_level}) r.i32(x);  // GZIP, rfuA, one parameter: the level
    }
    if (v.blocks.empty()) continue;
    (*vxr_at)[i] = static_cast<int64_t>(here());
    const auto n = static_cast<int32_t>(v.blocks.size());
    RecordBuilder r(d, 28 + 16 * static_cast<uint64_t>(n), 6);
    r.i64(0);
    r.i32(n);
    r.i32(n);
    for (const auto& b : v.blocks) r.i32(b.first);
    for (const auto& b : v.blocks) r.i32(b.last);
    for (const auto& b : v.blocks) r.i64(static_cast<int64_t>(b.offset));
  }
}

void CdfWriter::write_vdrs(Descriptors& area, const std::vector<int64_t>& cpr_at,
                           const std::vector<int64_t>& vxr_at) const {
  std::vector<uint8_t>& d = area.d;
  const auto here = [&] { return area.here(); };
  const size_t nv = vars_.size();
  for (size_t i = 0; i < nv; ++i) {
    const Var& v = *vars_[i];
    const std::vector<uint8_t> pad = details::pad_value(v.type, v.num_elems);
    const uint64_t size = 344 + 8 * v.dims.size() + pad.size();
    const uint64_t at = here();
    RecordBuilder r(d, size, 8);
    r.i64(i + 1 < nv ? static_cast<int64_t>(at + size) : 0);
    r.i32(static_cast<int32_t>(v.type));
    r.i32(static_cast<int32_t>(v.records - 1));
    r.i64(vxr_at[i]);
    r.i64(vxr_at[i]);
    r.i32((v.record_varying ? 1 : 0) | 2 | (options_.gzip_level > 0 ? 4 : 0));
    for (int32_t x : {0, 0, -1, -1}) r.i32(x);  // SRecords none, rfuB, rfuC, rfuF
    r.i32(v.num_elems);
    r.i32(static_cast<int32_t>(i));
    r.i64(cpr_at[i]);
    r.i32(options_.gzip_level > 0 ? static_cast<int32_t>(kBlockBytes / v.rec_bytes) : 0);
    r.name(v.name);
    r.i32(static_cast<int32_t>(v.dims.size()));
    for (int32_t s : v.dims) r.i32(s);
    for (size_t k = 0; k < v.dims.size(); ++k) r.i32(-1);  // every dimension varies
    r.raw(pad.data(), pad.size());
  }
}

void CdfWriter::write_attributes(Descriptors& area) const {
  std::vector<uint8_t>& d = area.d;
  const auto here = [&] { return area.here(); };
  for (size_t k = 0; k < attrs_.size(); ++k) {
    const Attr& a = *attrs_[k];
    std::vector<std::pair<int32_t, const AttrValue*>> es;
    if (a.global) {
      for (size_t e = 0; e < a.g_entries.size(); ++e) es.emplace_back(static_cast<int32_t>(e), &a.g_entries[e]);
    } else {
      for (const auto& [var, val] : a.z_entries) es.emplace_back(var, &val);
    }
    uint64_t entries_size = 0;
    int32_t max_num = -1;
    for (const auto& [num, val] : es) {
      entries_size += kAedrHead + val->bytes.size();
      max_num = std::max(max_num, num);
    }
    const uint64_t at = here();
    const int64_t head = es.empty() ? 0 : static_cast<int64_t>(at + kAdrSize);
    const auto count = static_cast<int32_t>(es.size());
    RecordBuilder r(d, kAdrSize, 4);
    r.i64(k + 1 < attrs_.size() ? static_cast<int64_t>(at + kAdrSize + entries_size) : 0);
    r.i64(a.global ? head : 0);
    r.i32(a.global ? 1 : 2);
    r.i32(static_cast<int32_t>(k));
    r.i32(a.global ? count : 0);
    r.i32(a.global ? max_num : -1);
    r.i32(0);
    r.i64(a.global ? 0 : head);
    r.i32(a.global ? 0 : count);
    r.i32(a.global ? -1 : max_num);
    r.i32(-1);
    r.name(a.name);
    for (size_t e = 0; e < es.size(); ++e) {
      const AttrValue& v = *es[e].second;
      const uint64_t size = kAedrHead + v.bytes.size();
      RecordBuilder x(d, size, a.global ? 5 : 9);
      x.i64(e + 1 < es.size() ? static_cast<int64_t>(here() - 12 + size) : 0);
      x.i32(static_cast<int32_t>(k));
      x.i32(v.type);
      x.i32(es[e].first);
      x.i32(v.num_elems);
      for (int32_t f : {(v.type == 51 || v.type == 52) ? 1 : 0, 0, 0, -1, -1}) x.i32(f);  // NumStrings, rfuB..E
      x.raw(v.bytes.data(), v.bytes.size());
    }
  }
}

Status CdfWriter::patch_gdr(uint64_t vdr0, uint64_t adr0) {
  const size_t nv = vars_.size();
  std::vector<uint8_t> g;
  RecordBuilder r(g, 84, 2);
  r.i64(0);  // no rVariables
  r.i64(static_cast<int64_t>(vdr0));
  r.i64(static_cast<int64_t>(adr0));
  r.i64(static_cast<int64_t>(end_));
  for (int32_t x : {0, static_cast<int32_t>(attrs_.size()), -1, 0, static_cast<int32_t>(nv)}) r.i32(x);
  r.i64(0);  // no UIRs
  for (int32_t x : {0, kLeapSecondsLastUpdated, -1}) r.i32(x);
  return write_at(8 + 312, g);
}

Status CdfWriter::finish_file() {
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!closed) {
    std::remove(part_.c_str());
    return Status::io_error(part_ + ": write failed: " + std::strerror(errno));
  }
  if (std::rename(part_.c_str(), path_.c_str()) != 0) {
    std::remove(part_.c_str());
    return Status::io_error(path_ + ": cannot rename " + part_ + ": " + std::strerror(errno));
  }
  return Status::ok();
}

}  // namespace fgmcal::cdf
