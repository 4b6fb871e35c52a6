// GZIP (RFC 1952) streams of compressed CDF records (CCR, CVVR), inflated
// with zlib into a buffer of the exact size the record claims.
#pragma once

#include <zlib.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace fgmcal::cdf::details {

// Deflate cannot expand more than ~1032:1: a claim beyond it is a lie that
// would otherwise allocate at the claimed size.
inline uint64_t max_inflated(uint64_t compressed) {
  return compressed * 1032 + 1024;
}

// Inflates the gzip stream [in, in + in_size) into exactly out_size bytes at
// `out`. Returns false (with *why) on a corrupt stream or another size.
inline bool gunzip(const uint8_t* in, uint64_t in_size, uint8_t* out, uint64_t out_size, std::string* why) {
  z_stream z{};
  if (inflateInit2(&z, 16 + MAX_WBITS) != Z_OK) {
    *why = "zlib inflateInit2 failed";
    return false;
  }
  uint64_t in_left = in_size, out_left = out_size;
  z.next_in = const_cast<Bytef*>(in);
  z.next_out = out;
  int rc = Z_OK;
  while (rc == Z_OK) {
    // zlib counts in uInt: feed and drain in pieces of at most 1 GiB.
    if (z.avail_in == 0 && in_left > 0) {
      z.avail_in = static_cast<uInt>(in_left < (1u << 30) ? in_left : (1u << 30));
      in_left -= z.avail_in;
    }
    if (z.avail_out == 0 && out_left > 0) {
      z.avail_out = static_cast<uInt>(out_left < (1u << 30) ? out_left : (1u << 30));
      out_left -= z.avail_out;
    }
    if (z.avail_in == 0 && z.avail_out == 0) break;
    rc = inflate(&z, Z_NO_FLUSH);
    if (rc == Z_BUF_ERROR && z.avail_out == 0 && out_left == 0) break;  // more data than claimed
    if (rc == Z_BUF_ERROR && z.avail_in == 0 && in_left == 0) break;    // stream cut short
  }
  const uint64_t produced = z.total_out;
  inflateEnd(&z);
  if (rc != Z_STREAM_END) {
    *why = rc == Z_DATA_ERROR ? "corrupt GZIP data" : "GZIP data ends early or inflates beyond the claimed size";
    return false;
  }
  if (produced != out_size) {
    *why = "GZIP data inflates to " + std::to_string(produced) + " bytes, not the " + std::to_string(out_size) +
           " claimed";
    return false;
  }
  return true;
}

}  // namespace fgmcal::cdf::details
