#include "fgmcal/l1_frames.h"

#include <cmath>

#include "fgm.pb.h"

namespace fgmcal {
namespace {

// Where the frame starting at row `a` ends (one past its last row).
size_t frame_end(const L1Series& s, size_t a, size_t max_samples) {
  const double start = s.rows[a].time, rate = s.rows[a].params.rate_hz;
  size_t b = a + 1;
  while (b < s.rows.size() && b - a < max_samples && s.header_of_row[b] == s.header_of_row[a] &&
         s.rows[b].time > s.rows[b - 1].time &&
         std::fabs(start + static_cast<double>(b - a) / rate - s.rows[b].time) <= kGridTolerance)
    ++b;
  return b;
}

}  // namespace

std::vector<RecordingFrame> l1_to_frames(const L1Series& s, const std::string& probe, size_t max_samples) {
  std::vector<RecordingFrame> out;
  themis::fgm::v1::RawFrame f;
  uint64_t seq = 0;
  for (size_t a = 0; a < s.rows.size();) {
    const size_t b = frame_end(s, a, max_samples == 0 ? 1 : max_samples);
    const auto& hed = s.headers[s.header_of_row[a]];
    const SampleParams& p = s.rows[a].params;
    f.Clear();
    f.set_probe(probe);
    f.set_datatype(static_cast<themis::fgm::v1::DataType>(static_cast<int>(s.type)));
    f.set_sequence(seq++);
    f.set_start_time(s.rows[a].time);
    f.set_sample_rate(p.rate_hz);
    f.set_range(p.range[0]);
    f.set_mode(p.mode);
    f.set_filter(p.filter);
    f.set_header(std::string(reinterpret_cast<const char*>(hed.data()), hed.size()));
    for (size_t i = a; i < b; ++i) {
      f.add_b1(s.rows[i].b[0]);
      f.add_b2(s.rows[i].b[1]);
      f.add_b3(s.rows[i].b[2]);
    }
    RecordingFrame r;
    r.recv_time = s.rows[a].time;
    r.topic = probe;
    f.SerializeToString(&r.payload);
    out.push_back(std::move(r));
    a = b;
  }
  return out;
}

}  // namespace fgmcal
