// accept_frame: one case per reason a payload is not a frame to calibrate
// (the receiver and `fgmcal apply` on recordings both decide with it), each
// built from a good frame with exactly one defect, plus the good frame itself.
// Reject::kTooManyParts is the receiver's (a message of more than two parts)
// and is tested end to end (tests/daemon/test_fgmcald.py).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "fgm.pb.h"
#include "fgmcal/raw_frame_check.h"

namespace fgmcal {
namespace {

namespace pb = themis::fgm::v1;

constexpr uint32_t kAllProbesHaveCal = 0x1f;

pb::RawFrame good(int n = 8) {
  pb::RawFrame f;
  f.set_probe("thb");
  f.set_datatype(pb::FGL);
  f.set_sequence(42);
  f.set_start_time(1.7e9);
  f.set_sample_rate(16);
  f.set_range(9);
  f.set_spin_period(3.0);
  for (int i = 0; i < n; ++i) {
    f.add_b1(i);
    f.add_b2(-i);
    f.add_b3(2 * i);
  }
  return f;
}

Acceptance accept(const std::string& bytes, size_t max_samples = 64, uint32_t with_cal = kAllProbesHaveCal) {
  pb::RawFrame scratch;
  RawFrameView view;
  return accept_frame(bytes.data(), bytes.size(), max_samples, with_cal, &scratch, &view);
}
Acceptance accept(const pb::RawFrame& f, size_t max_samples = 64, uint32_t with_cal = kAllProbesHaveCal) {
  return accept(f.SerializeAsString(), max_samples, with_cal);
}

// The reason and that the detail says `says`.
void expect_rejected(const Acceptance& a, Reject reason, const std::string& says) {
  const auto* r = std::get_if<Rejection>(&a);
  ASSERT_NE(r, nullptr) << "accepted, expected " << reject_name(reason);
  EXPECT_EQ(r->reason, reason) << reject_name(r->reason) << ": " << r->detail;
  EXPECT_NE(r->detail.find(says), std::string::npos) << r->detail;
}

TEST(AcceptFrame, AGoodFrameIsAcceptedWithItsParameters) {
  const Acceptance a = accept(good());
  const auto* f = std::get_if<AcceptedFrame>(&a);
  ASSERT_NE(f, nullptr) << std::get<Rejection>(a).detail;
  EXPECT_EQ(f->probe, 1);
  EXPECT_EQ(f->params.type, DataType::kFgl);
  EXPECT_EQ(f->params.rate_hz, 16.0);
  EXPECT_EQ(f->params.range[0], 9);
  EXPECT_EQ(f->params.range[2], 9);
  EXPECT_EQ(f->params.spin_period, 3.0);
}

TEST(AcceptFrame, BytesThatAreNotARawFrameAreMalformed) {
  expect_rejected(accept(std::string("\xff\xff\xff\xff not protobuf", 17)), Reject::kMalformed, "not a RawFrame");
}

TEST(AcceptFrame, AProbeOutsideThaToTheIsUnknown) {
  pb::RawFrame f = good();
  f.set_probe("thf");
  expect_rejected(accept(f), Reject::kUnknownProbe, "'thf'");
}

TEST(AcceptFrame, AProbeWithoutACalFileIsNoCal) {
  expect_rejected(accept(good(), 64, kAllProbesHaveCal & ~(1u << 1)), Reject::kNoCal, "thb: no cal file");
}

TEST(AcceptFrame, AxesOfDifferentLengthsAreALengthMismatch) {
  pb::RawFrame f = good();
  f.add_b3(7);
  expect_rejected(accept(f), Reject::kLengthMismatch, "8/8/9");
}

TEST(AcceptFrame, NoSamplesIsEmpty) {
  expect_rejected(accept(good(0)), Reject::kEmpty, "zero samples");
}

TEST(AcceptFrame, ANonFiniteStartTimeIsABadTime) {
  pb::RawFrame f = good();
  f.set_start_time(std::numeric_limits<double>::quiet_NaN());
  expect_rejected(accept(f), Reject::kBadTime, "start_time");
}

TEST(AcceptFrame, ANegativeRateARateTheInstrumentLacksAndFglWithoutRateAreBadRates) {
  pb::RawFrame f = good();
  f.set_sample_rate(-4);
  expect_rejected(accept(f), Reject::kBadRate, "sample_rate");
  f.set_sample_rate(10);
  expect_rejected(accept(f), Reject::kBadRate, "claims 10 Hz");
  f.set_sample_rate(0);
  expect_rejected(accept(f), Reject::kBadRate, "FGL frame without sample_rate");
}

TEST(AcceptFrame, AHeaderOtherThan16BytesIsABadHeader) {
  pb::RawFrame f = good();
  f.set_header(std::string(15, '\0'));
  expect_rejected(accept(f), Reject::kBadHeader, "15 bytes");
}

TEST(AcceptFrame, RangeModeFilterDatatypeAndSpinPeriodOutOfBoundsAreBadFields) {
  pb::RawFrame f = good();
  f.set_range(16);
  expect_rejected(accept(f), Reject::kBadField, "range/mode/filter");
  f = good();
  f.set_mode(4);
  expect_rejected(accept(f), Reject::kBadField, "range/mode/filter");
  f = good();
  f.set_datatype(static_cast<pb::DataType>(3));
  expect_rejected(accept(f), Reject::kBadField, "datatype");
  f = good();
  f.set_spin_period(0.1);
  expect_rejected(accept(f), Reject::kBadField, "spin_period");
}

TEST(AcceptFrame, MoreSamplesThanASlotHoldsIsOversized) {
  expect_rejected(accept(good(65), 64), Reject::kOversized, "65 samples > ring.max_samples 64");
  EXPECT_TRUE(std::holds_alternative<AcceptedFrame>(accept(good(64), 64)));
}

}  // namespace
}  // namespace fgmcal
