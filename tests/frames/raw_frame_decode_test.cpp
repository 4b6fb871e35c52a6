// The in-place RawFrame decode against protobuf's own parser, the oracle:
// whatever it reads in place must be exactly what the parser gives, and
// whatever it declines the parser decides.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "fgm.pb.h"
#include "fgmcal/raw_frame_check.h"

namespace fgmcal {
namespace {

namespace pb = themis::fgm::v1;

pb::RawFrame frame(int n = 64) {
  pb::RawFrame f;
  f.set_probe("thc");
  f.set_datatype(pb::FGH);
  f.set_sequence(1234567890123ull);
  f.set_start_time(1.7e9 + 0.25);
  f.set_sample_rate(128);
  f.set_range(9);
  f.set_mode(0);
  f.set_filter(2);
  f.set_spin_period(3.03);
  f.set_sun_pulse_time(1.7e9 - 1.5);
  for (int i = 0; i < n; ++i) {
    f.add_b1(i * 1000 - 7);
    f.add_b2(-i * 77 + (1 << 30));
    f.add_b3(i ^ 0x5a5a);
  }
  return f;
}

std::vector<int32_t> counts(const RawFrameView& v, int c) {
  std::vector<int32_t> out(v.n[c]);
  v.copy_counts(c, out.data());
  return out;
}

void expect_same(const RawFrameView& a, const RawFrameView& b) {
  EXPECT_EQ(a.probe, b.probe);
  EXPECT_EQ(a.header, b.header);
  EXPECT_EQ(a.datatype, b.datatype);
  EXPECT_EQ(a.sequence, b.sequence);
  EXPECT_EQ(std::memcmp(&a.start_time, &b.start_time, 8), 0);
  EXPECT_EQ(std::memcmp(&a.sample_rate, &b.sample_rate, 8), 0);
  EXPECT_EQ(std::memcmp(&a.spin_period, &b.spin_period, 8), 0);
  EXPECT_EQ(std::memcmp(&a.sun_pulse_time, &b.sun_pulse_time, 8), 0);
  EXPECT_EQ(a.range, b.range);
  EXPECT_EQ(a.mode, b.mode);
  EXPECT_EQ(a.filter, b.filter);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(counts(a, c), counts(b, c)) << c;
}

// Decodes `bytes` in place and checks it against the parser.
bool in_place_matches_parser(const std::string& bytes) {
  RawFrameView v;
  const bool fast = decode_raw_frame_in_place(bytes.data(), bytes.size(), &v);
  if (fast) {
    pb::RawFrame parsed;
    EXPECT_TRUE(parsed.ParseFromString(bytes));
    expect_same(v, view_of(parsed));
  }
  return fast;
}

std::string varint(uint64_t v) {
  std::string s;
  while (v >= 0x80) {
    s += static_cast<char>(v | 0x80);
    v >>= 7;
  }
  return s + static_cast<char>(v);
}

TEST(RawFrameDecode, ReadsWhatEncodersWriteExactlyAsTheParser) {
  for (int n : {1, 3, 64, 4096}) {
    EXPECT_TRUE(in_place_matches_parser(frame(n).SerializeAsString())) << n;
  }
  pb::RawFrame h = frame(16);
  h.set_header(std::string("\x01\x02\x03\x04\x05\x06\x07\x08\x09\x0a\x0b\x0c\x0d\x0e\x0f\x10", 16));
  h.set_datatype(static_cast<pb::DataType>(-3));  // an open enum keeps any value (10-byte varint)
  EXPECT_TRUE(in_place_matches_parser(h.SerializeAsString()));
  pb::RawFrame empty;
  empty.set_probe("tha");
  EXPECT_TRUE(in_place_matches_parser(empty.SerializeAsString()));
}

TEST(RawFrameDecode, KeepsTheLastScalarAsTheParser) {
  std::string b = frame(8).SerializeAsString();
  b += varint(3 << 3 | 0) + varint(42);             // sequence again: the last wins
  b += varint(6 << 3 | 0) + varint(0x1'0000'0007);  // a uint32 keeps the low 32 bits
  EXPECT_TRUE(in_place_matches_parser(b));
  RawFrameView v;
  ASSERT_TRUE(decode_raw_frame_in_place(b.data(), b.size(), &v));
  EXPECT_EQ(v.sequence, 42u);
  EXPECT_EQ(v.range, 7u);
}

TEST(RawFrameDecode, LeavesEveryOtherLayoutToTheParser) {
  const std::string good = frame(8).SerializeAsString();
  RawFrameView v;
  std::vector<std::string> others = {
      good + varint(11 << 3 | 2) + varint(4) + std::string("\1\0\0\0", 4),  // b1 in two runs (concatenated)
      good + varint(12 << 3 | 5) + std::string("\1\0\0\0", 4),              // b2 unpacked
      good + varint(4 << 3 | 0) + varint(7),             // start_time as a varint: unknown to protobuf
      good + varint(60 << 3 | 3) + varint(60 << 3 | 4),  // a group
      good.substr(0, good.size() - 3),                   // truncated
      good + varint(11 << 3 | 2) + varint(3) + "abc",    // a run that is not whole int32s
      std::string("\x00", 1) + good,                     // field 0
      good + varint(50 << 3 | 0) + varint(123456789),    // unknown fields, of every wire type
      good + varint(51 << 3 | 2) + varint(3) + "abc",
      good + varint(52 << 3 | 5) + std::string("wxyz"),
      good + varint(53 << 3 | 1) + std::string("12345678"),
      std::string("\x8a\x00", 2) + varint(3) + "tha" + good,  // an overlong tag (field 1 in 2 bytes)
      // A 6-byte tag, which the parser refuses (fuzz_raw_frame found it read here).
      good + std::string("\x8a\x8a\x8a\x8a\x8a\x00", 6) + varint(0),
  };
  // A first probe that is not UTF-8, then a valid one: the parser fails on
  // the first although the last would be kept (fuzz_raw_frame found it).
  others.push_back(varint(1 << 3 | 2) + varint(3) + "\xb5he" + good);
  pb::RawFrame other = frame(8);
  other.set_probe("thx");  // not one of the five: the parser's (and refused)
  others.push_back(other.SerializeAsString());
  for (size_t i = 0; i < others.size(); ++i) {
    EXPECT_FALSE(decode_raw_frame_in_place(others[i].data(), others[i].size(), &v)) << i;
  }
}

TEST(RawFrameDecode, AcceptFrameGivesTheSameVerdictOnBothPaths) {
  // accept_frame (in place) against check_raw_frame on the parsed frame.
  std::vector<pb::RawFrame> frames = {frame(8), frame(4096), frame(0)};
  frames.push_back(frame(8));
  frames.back().set_sample_rate(100);  // FGH is 128 Hz: bad rate
  frames.push_back(frame(8));
  frames.back().clear_b3();  // length mismatch
  frames.push_back(frame(8));
  frames.back().set_spin_period(1e-308);
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string b = frames[i].SerializeAsString();
    pb::RawFrame scratch;
    RawFrameView v;
    const Acceptance a = accept_frame(b.data(), b.size(), 4096, 0x1f, &scratch, &v);
    SampleParams p;
    std::string detail;
    const Reject want = check_raw_frame(frames[i], 4096, &p, &detail);
    if (want == Reject::kAccepted) {
      ASSERT_TRUE(std::holds_alternative<AcceptedFrame>(a)) << i;
      EXPECT_EQ(std::get<AcceptedFrame>(a).params.rate_hz, p.rate_hz);
      EXPECT_EQ(std::get<AcceptedFrame>(a).probe, 2);
    } else {
      ASSERT_TRUE(std::holds_alternative<Rejection>(a)) << i;
      EXPECT_EQ(std::get<Rejection>(a).reason, want) << i;
      EXPECT_EQ(std::get<Rejection>(a).detail, detail) << i;
    }
  }
  const std::string junk = "\xff\xff\xff";
  pb::RawFrame scratch;
  RawFrameView v;
  const Acceptance a = accept_frame(junk.data(), junk.size(), 4096, 0x1f, &scratch, &v);
  ASSERT_TRUE(std::holds_alternative<Rejection>(a));
  EXPECT_EQ(std::get<Rejection>(a).reason, Reject::kMalformed);
}

}  // namespace
}  // namespace fgmcal
