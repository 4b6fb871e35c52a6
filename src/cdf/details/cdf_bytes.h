// Bounds-checked access to a CDF file's internal records (CDF.md s.5
// "Conventions"): record fields are big-endian whatever the encoding; an
// offset field is 8 bytes in v3 and 4 in v2.6. Every read is checked against
// the record's own size and the file's, so a bad offset is an error value.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>

namespace fgmcal::cdf::details {

inline uint32_t load_be32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}
inline uint64_t load_be64(const uint8_t* p) {
  return (uint64_t{load_be32(p)} << 32) | load_be32(p + 4);
}

// One internal record: [start, start + size) of the file, read field by field.
class RecordCursor {
 public:
  // Opens the record at `offset`; ok() is false (with why()) when its header
  // or its claimed size does not fit in `file`.
  RecordCursor(std::span<const uint8_t> file, uint64_t offset, bool v3) : file_(file), v3_(v3) {
    const uint64_t head = v3 ? 12 : 8;
    if (offset < 8 || offset > file.size() || file.size() - offset < head) {
      fail("record offset " + std::to_string(offset) + " outside the file (" + std::to_string(file.size()) + " bytes)");
      return;
    }
    const uint8_t* p = file.data() + offset;
    const uint64_t size = v3 ? load_be64(p) : load_be32(p);
    type_ = static_cast<int32_t>(load_be32(p + (v3 ? 8 : 4)));
    if (size < head || size > file.size() - offset) {
      fail("record at " + std::to_string(offset) + " claims " + std::to_string(size) + " bytes, beyond the file");
      return;
    }
    start_ = offset;
    size_ = size;
    at_ = head;
  }

  bool ok() const { return ok_; }
  const std::string& why() const { return why_; }
  int32_t type() const { return type_; }
  uint64_t start() const { return start_; }
  uint64_t size() const { return size_; }
  uint64_t position() const { return at_; }
  void seek(uint64_t pos) { at_ = pos; }

  int32_t i32() {
    if (!need(4)) return 0;
    const int32_t v = static_cast<int32_t>(load_be32(here()));
    at_ += 4;
    return v;
  }
  // An offset or size field: 8 bytes in v3, 4 in v2.6.
  uint64_t off() {
    if (v3_) {
      if (!need(8)) return 0;
      const uint64_t v = load_be64(here());
      at_ += 8;
      return v;
    }
    return static_cast<uint32_t>(i32());
  }
  // A NUL-padded name of 256 (v3) or 64 (v2.6) bytes.
  std::string name() {
    const size_t n = v3_ ? 256 : 64;
    if (!need(n)) return {};
    const char* c = reinterpret_cast<const char*>(here());
    at_ += n;
    return std::string(c, strnlen(c, n));
  }
  // `n` raw bytes of the record from the current position (nullptr if short).
  const uint8_t* bytes(uint64_t n) {
    if (!need(n)) return nullptr;
    const uint8_t* p = here();
    at_ += n;
    return p;
  }
  uint64_t remaining() const { return ok_ && at_ <= size_ ? size_ - at_ : 0; }

 private:
  bool need(uint64_t n) {
    if (!ok_) return false;
    if (at_ > size_ || size_ - at_ < n) {
      fail("record at " + std::to_string(start_) + " (type " + std::to_string(type_) + ", " + std::to_string(size_) +
           " bytes) too short for its fields");
      return false;
    }
    return true;
  }
  const uint8_t* here() const { return file_.data() + start_ + at_; }
  void fail(std::string why) {
    if (ok_) why_ = std::move(why);
    ok_ = false;
  }
  std::span<const uint8_t> file_;
  bool v3_;
  bool ok_ = true;
  std::string why_;
  int32_t type_ = 0;
  uint64_t start_ = 0, size_ = 0, at_ = 0;
};

// Record types (CDF.md s.1).
enum RecordType : int32_t {
  kCdr = 1,
  kGdr = 2,
  kRvdr = 3,
  kAdr = 4,
  kAgredr = 5,
  kVxr = 6,
  kVvr = 7,
  kZvdr = 8,
  kAzedr = 9,
  kCcr = 10,
  kCpr = 11,
  kCvvr = 13,
};

// The most links followed along one chain (VDRs, ADRs, entries, VXRs): a
// cycle in a hostile file ends here.
inline constexpr size_t kMaxChain = 1u << 20;

// Swaps each `width`-byte element of `data` in place (width 1 is a no-op).
inline void swap_elements(uint8_t* data, size_t bytes, size_t width) {
  if (width <= 1) return;
  for (size_t i = 0; i + width <= bytes; i += width)
    for (size_t a = i, b = i + width - 1; a < b; ++a, --b) std::swap(data[a], data[b]);
}

}  // namespace fgmcal::cdf::details
