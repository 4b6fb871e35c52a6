// A HAPI data response in binary (section 3.7.4): fixed-size records of the
// time's characters, then doubles and int32s, little-endian (x86-64, as the
// archive's blobs hold the doubles). Made a frame's span at a time, in
// place, into a chunk that the request's own thread sends when it is full.
#include <algorithm>
#include <cstring>
#include <vector>

#include "details/hapi_impl.h"

namespace fgmcal {
namespace {

// One chunk of 512 KiB, sent by the request's thread when full. A writer
// thread sending queued chunks while the next were made (until 2026-12-24)
// was slower on two cores: the maker, the writer and the client are then
// three busy threads. 30 interleaved whole-day requests each, two servers on
// one database: the writer thread's median 0.251-0.270 s against 0.219-0.228 s
// sent in place (pair ratios 1.08-1.20). Sent in place, 256 KiB chunks were
// slower (pair ratio 0.81 against 512) and 1 or 2 MiB no better (0.94, 1.08).
constexpr size_t kChunkBytes = size_t{512} << 10;

// Records made a block at a time, the times of the block first, then its
// values (B and the tail in one loop), while the block stays in L1: 256 of
// 59 bytes.
constexpr uint32_t kBlockRecords = 256;

// flags and cal_version are the frame's: the same bytes in each record.
struct Tail {
  char bytes[8];
  size_t len = 0;
};

Tail tail_of(const StoredFrame& f, const DataRequest& rq) {
  Tail t;
  if (rq.want[kFlags]) {
    const auto v = static_cast<int32_t>(f.flags);
    std::memcpy(t.bytes, &v, 4);
    t.len += 4;
  }
  if (rq.want[kCalVersion]) {
    const auto v = static_cast<int32_t>(f.cal_version);
    std::memcpy(t.bytes + t.len, &v, 4);
    t.len += 4;
  }
  return t;
}

// B of sample k of src's arrays at r: 24 bytes.
inline void put_b(char* r, const unsigned char* const src[3], uint32_t k) {
  std::memcpy(r, src[0] + k * sizeof(double), sizeof(double));
  std::memcpy(r + 8, src[1] + k * sizeof(double), sizeof(double));
  std::memcpy(r + 16, src[2] + k * sizeof(double), sizeof(double));
}

// The records of samples [i, i + n) of f at p, `rec` bytes each.
// REQUIRES: n <= kBlockRecords.
void make_block(char* p, const StoredFrame& f, uint32_t i, uint32_t n, size_t rec, const DataRequest& rq,
                const Tail& tail, HapiTimeFormatter& tf) {
  tf.format_samples(f.start_time, f.sample_rate, i, n, p, rec);
  char* q = p + HapiTimeFormatter::kLength;
  if (rq.want[kB]) {
    const unsigned char* const src[3] = {f.bx + size_t{i} * sizeof(double), f.by + size_t{i} * sizeof(double),
                                         f.bz + size_t{i} * sizeof(double)};
    if (tail.len == 8) {
      // Every parameter (the usual request): B and the tail in one pass,
      // the tail held in a register (a tenth of the record maker's time
      // against a second pass over the block).
      for (uint32_t k = 0; k < n; ++k) {
        put_b(q + k * rec, src, k);
        std::memcpy(q + k * rec + 24, tail.bytes, 8);
      }
      return;
    }
    for (uint32_t k = 0; k < n; ++k) put_b(q + k * rec, src, k);
    q += 3 * sizeof(double);
  }
  if (tail.len == 8) {
    for (uint32_t k = 0; k < n; ++k) std::memcpy(q + k * rec, tail.bytes, 8);
  } else if (tail.len == 4) {
    for (uint32_t k = 0; k < n; ++k) std::memcpy(q + k * rec, tail.bytes, 4);
  }
}

}  // namespace

void HapiServer::Impl::stream_binary(const DataRequest& rq, const std::string& header, httplib::DataSink& sink) const {
  const size_t rec = binary_record_bytes(rq);
  std::vector<char> chunk(kChunkBytes);
  size_t used = 0;
  bool alive = header.empty() || sink.write(header.data(), header.size());
  const auto flush = [&] {
    if (used > 0 && alive) alive = sink.write(chunk.data(), used);
    used = 0;
  };
  HapiTimeFormatter tf;
  const Status s = with_spans(rq, ArchiveReader::Columns::kValues, [&](const StoredFrame& f, uint32_t i, uint32_t end) {
    const Tail tail = tail_of(f, rq);
    while (i < end && alive) {
      const size_t room = (kChunkBytes - used) / rec;
      if (room == 0) {
        flush();
        continue;
      }
      const auto n = static_cast<uint32_t>(std::min<size_t>({room, end - i, kBlockRecords}));
      make_block(chunk.data() + used, f, i, n, rec, rq, tail, tf);
      used += n * rec;
      i += n;
    }
    return alive;
  });
  // An error after the stream began (section 3.7.5): what was made is sent,
  // and the response ends short of its length.
  flush();
  if (s.is_ok() && alive) sink.done();
}

}  // namespace fgmcal
