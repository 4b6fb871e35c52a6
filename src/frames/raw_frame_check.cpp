#include "fgmcal/raw_frame_check.h"

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <span>

#include "fgmcal/fgm_header.h"

namespace fgmcal {
namespace {

Reject fail(Reject r, const RawFrameView& raw, std::string* detail, const std::string& what) {
  if (detail) *detail = std::string(raw.probe.substr(0, 16)) + " seq " + std::to_string(raw.sequence) + ": " + what;
  return r;
}

// protobuf's wire format (protobuf.dev/programming-guides/encoding): a tag
// varint (field << 3 | wire type), then a varint (0), 8 bytes (1), a
// length-prefixed run (2) or 4 bytes (5).
struct Wire {
  const unsigned char* p;
  const unsigned char* end;

  bool varint(uint64_t* v) {
    uint64_t x = 0;
    for (int shift = 0; shift < 70 && p < end; shift += 7) {
      const unsigned char b = *p++;
      x |= static_cast<uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) {
        *v = x;
        return true;
      }
    }
    return false;  // truncated or longer than 10 bytes: the full parser decides
  }
  bool fixed64(double* v) {
    if (end - p < 8) return false;
    std::memcpy(v, p, 8);  // little-endian IEEE 754, as on this target
    p += 8;
    return true;
  }
  bool length(std::string_view* v) {
    uint64_t n = 0;
    if (!varint(&n) || n > static_cast<uint64_t>(end - p)) return false;
    *v = std::string_view(reinterpret_cast<const char*>(p), static_cast<size_t>(n));
    p += n;
    return true;
  }
};

static_assert(std::endian::native == std::endian::little, "the in-place decode reads wire bytes as host values");

}  // namespace

void RawFrameView::copy_counts(int c, int32_t* out) const {
  if (n[c]) std::memcpy(out, counts[c], n[c] * sizeof(int32_t));
}

RawFrameView view_of(const themis::fgm::v1::RawFrame& raw) {
  RawFrameView v;
  v.probe = raw.probe();
  v.header = raw.header();
  v.datatype = raw.datatype();
  v.sequence = raw.sequence();
  v.start_time = raw.start_time();
  v.sample_rate = raw.sample_rate();
  v.spin_period = raw.spin_period();
  v.sun_pulse_time = raw.sun_pulse_time();
  v.range = raw.range();
  v.mode = raw.mode();
  v.filter = raw.filter();
  const google::protobuf::RepeatedField<int32_t>* f[3] = {&raw.b1(), &raw.b2(), &raw.b3()};
  for (int c = 0; c < 3; ++c) {
    v.counts[c] = reinterpret_cast<const unsigned char*>(f[c]->data());
    v.n[c] = static_cast<size_t>(f[c]->size());
  }
  return v;
}

bool decode_raw_frame_in_place(const void* payload, size_t size, RawFrameView* out) {
  RawFrameView v;
  Wire w{static_cast<const unsigned char*>(payload), static_cast<const unsigned char*>(payload) + size};
  bool seen_counts[3] = {false, false, false};
  while (w.p < w.end) {
    uint64_t tag = 0;
    const unsigned char* tag_at = w.p;
    if (!w.varint(&tag) || tag > 0xffffffffu) return false;
    // Encoders write a tag in its shortest form; protobuf's parser refuses a
    // tag longer than 5 bytes (a 6-byte overlong tag was read here and
    // refused there: found by fuzz_raw_frame), so any overlong tag is its.
    size_t shortest = 1;
    for (uint64_t t = tag >> 7; t; t >>= 7) ++shortest;
    if (static_cast<size_t>(w.p - tag_at) != shortest) return false;
    const uint32_t field = static_cast<uint32_t>(tag >> 3), type = static_cast<uint32_t>(tag & 7);
    if (field == 0) return false;
    uint64_t u = 0;
    // A known field with another wire type than declared is, to protobuf,
    // an unknown field (or a packed field sent unpacked): leave it to the parser.
    switch (field) {
      case 1:
        if (type != 2 || !w.length(&v.probe)) return false;
        // Every occurrence must be UTF-8 for the parser (proto3), not only
        // the last one kept: anything but ASCII is left to it (found by fuzz_raw_frame).
        for (char ch : v.probe)
          if (static_cast<unsigned char>(ch) >= 0x80) return false;
        continue;
      case 10:
        if (type != 2 || !w.length(&v.header)) return false;
        continue;
      case 2:
      case 3:
      case 6:
      case 7:
      case 8:
        if (type != 0 || !w.varint(&u)) return false;
        // As protobuf: int32 and uint32 keep the low 32 bits; the last occurrence wins.
        if (field == 2) v.datatype = static_cast<int32_t>(static_cast<uint32_t>(u));
        if (field == 3) v.sequence = u;
        if (field == 6) v.range = static_cast<uint32_t>(u);
        if (field == 7) v.mode = static_cast<uint32_t>(u);
        if (field == 8) v.filter = static_cast<uint32_t>(u);
        continue;
      case 4:
      case 5:
      case 9:
      case 14: {
        double d = 0;
        if (type != 1 || !w.fixed64(&d)) return false;
        (field == 4 ? v.start_time : field == 5 ? v.sample_rate : field == 9 ? v.spin_period : v.sun_pulse_time) = d;
        continue;
      }
      case 11:
      case 12:
      case 13: {
        const int c = static_cast<int>(field) - 11;
        std::string_view run;
        // Twice (protobuf concatenates the runs) or not a whole number of values: the parser's.
        if (type != 2 || seen_counts[c] || !w.length(&run) || run.size() % 4 != 0) return false;
        seen_counts[c] = true;
        v.counts[c] = reinterpret_cast<const unsigned char*>(run.data());
        v.n[c] = run.size() / 4;
        continue;
      }
      default:  // an unknown field (a newer sender, or noise): the parser's, which knows every rule for it
        return false;
    }
  }
  // proto3 strings must be UTF-8 or the parse fails; one of the five names
  // is ASCII, and any other probe is left to the parser (and then refused).
  if (probe_index(v.probe) < 0) return false;
  *out = v;
  return true;
}

Reject check_raw_frame(const themis::fgm::v1::RawFrame& raw, size_t max_samples, SampleParams* out,
                       std::string* detail) {
  return check_raw_frame(view_of(raw), max_samples, out, detail);
}

Reject check_raw_frame(const RawFrameView& raw, size_t max_samples, SampleParams* out, std::string* detail) {
  const size_t n = raw.n[0];
  if (raw.n[1] != n || raw.n[2] != n) {
    return fail(Reject::kLengthMismatch, raw, detail,
                "b1/b2/b3 lengths " + std::to_string(raw.n[0]) + "/" + std::to_string(raw.n[1]) + "/" +
                    std::to_string(raw.n[2]));
  }
  if (n == 0) return fail(Reject::kEmpty, raw, detail, "zero samples");
  if (n > max_samples) {
    return fail(Reject::kOversized, raw, detail,
                std::to_string(n) + " samples > ring.max_samples " + std::to_string(max_samples));
  }
  if (!std::isfinite(raw.start_time)) return fail(Reject::kBadTime, raw, detail, "start_time not finite");
  if (raw.datatype < 0 || raw.datatype > 2) return fail(Reject::kBadField, raw, detail, "unknown datatype");
  if (raw.range > 15 || raw.mode > 3 || raw.filter > 3) {
    return fail(Reject::kBadField, raw, detail, "range/mode/filter out of bounds");
  }
  if (!(raw.spin_period == 0.0 || valid_spin_period(raw.spin_period))) {
    return fail(Reject::kBadField, raw, detail,
                "spin_period " + std::to_string(raw.spin_period) + " s outside 0.5..60 s (0: the cal record's)");
  }
  SampleParams p;
  p.type = static_cast<DataType>(raw.datatype);
  // proto3 cannot tell an unset range from 0; without a header, 0 means the nominal range 8.
  const uint8_t range = raw.range == 0 ? 8 : static_cast<uint8_t>(raw.range);
  p.range[0] = p.range[1] = p.range[2] = range;
  p.mode = static_cast<uint8_t>(raw.mode);
  p.filter = p.type == DataType::kFge ? 0 : static_cast<uint8_t>(raw.filter);
  p.spin_period = raw.spin_period;
  double rate = raw.sample_rate;
  if (!std::isfinite(rate) || rate < 0) return fail(Reject::kBadRate, raw, detail, "sample_rate not >= 0");
  if (!raw.header.empty()) {
    const auto* bytes = reinterpret_cast<const uint8_t*>(raw.header.data());
    const auto h = FgmHeader::decode(std::span<const uint8_t>(bytes, raw.header.size()));
    if (!h) {
      return fail(Reject::kBadHeader, raw, detail,
                  "header has " + std::to_string(raw.header.size()) + " bytes, not 16");
    }
    for (int i = 0; i < 3; ++i) p.range[i] = h->range[i];
    p.mode = h->mode;
    p.filter = p.type == DataType::kFge ? 0 : h->filter_mode;
    rate = sample_rate_for(p.type, h->rate_code);
  }
  if (rate == 0.0) {
    if (p.type == DataType::kFgl) return fail(Reject::kBadRate, raw, detail, "FGL frame without sample_rate or header");
    rate = sample_rate_for(p.type, 0);
  }
  if (!valid_sample_rate(p.type, rate)) {
    // The rates the instrument has (the document and the mission's code); an
    // absurd but finite rate (1e-300 Hz) would otherwise give absurd values.
    char claimed[32];
    std::snprintf(claimed, sizeof claimed, "%g", rate);
    return fail(Reject::kBadRate, raw, detail,
                std::string(data_type_name(p.type)) + " claims " + claimed + " Hz; it is " +
                    (p.type == DataType::kFgh   ? "always 128 Hz"
                     : p.type == DataType::kFge ? "always 8 Hz"
                                                : "4..512 Hz in powers of two"));
  }
  p.rate_hz = rate;
  *out = p;
  return Reject::kAccepted;
}

Acceptance accept_frame(const void* payload, size_t size, size_t max_samples, uint32_t probes_with_cal,
                        themis::fgm::v1::RawFrame* scratch, RawFrameView* view) {
  if (!decode_raw_frame_in_place(payload, size, view)) {
    if (!scratch->ParseFromArray(payload, static_cast<int>(size))) {
      return Rejection{Reject::kMalformed, "payload of " + std::to_string(size) + " bytes is not a RawFrame"};
    }
    *view = view_of(*scratch);
  }
  const int probe = probe_index(view->probe);
  if (probe < 0) return Rejection{Reject::kUnknownProbe, "probe '" + std::string(view->probe.substr(0, 32)) + "'"};
  AcceptedFrame a;
  a.probe = static_cast<uint8_t>(probe);
  std::string detail;
  const Reject r = check_raw_frame(*view, max_samples, &a.params, &detail);
  if (r != Reject::kAccepted) return Rejection{r, std::move(detail)};
  if (!(probes_with_cal & (1u << probe))) {
    return Rejection{Reject::kNoCal, std::string(kProbeNames[a.probe]) + ": no cal file"};
  }
  return a;
}

}  // namespace fgmcal
