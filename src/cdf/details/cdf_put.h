// Building CDF internal records for the writer: big-endian fields (CDF.md
// s.5 "Conventions"), names NUL-padded to 256 bytes (v3).
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fgmcal/cdf.h"

namespace fgmcal::cdf::details {

// Appends one record to `out`: RecordSize and RecordType first, then the fields in order.
struct RecordBuilder {
  std::vector<uint8_t>& b;
  RecordBuilder(std::vector<uint8_t>& out, uint64_t size, int32_t type) : b(out) {
    i64(static_cast<int64_t>(size));
    i32(type);
  }
  void i32(int32_t v) {
    for (int s = 24; s >= 0; s -= 8) b.push_back(static_cast<uint8_t>(static_cast<uint32_t>(v) >> s));
  }
  void i64(int64_t v) {
    for (int s = 56; s >= 0; s -= 8) b.push_back(static_cast<uint8_t>(static_cast<uint64_t>(v) >> s));
  }
  void name(const std::string& n) {
    const size_t k = b.size();
    b.resize(k + 256, 0);
    std::memcpy(b.data() + k, n.data(), std::min<size_t>(n.size(), 255));
  }
  void raw(const void* p, size_t n) {
    const auto* c = static_cast<const uint8_t*>(p);
    b.insert(b.end(), c, c + n);
  }
};

// The pad value the field's readers default to (CDF.md s.5: cdflib's), one
// value in host order (the writer's encoding is the host's, little-endian).
std::vector<uint8_t> pad_value(Type t, int32_t num_elems);

}  // namespace fgmcal::cdf::details
