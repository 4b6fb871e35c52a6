#include "fgmcal/fgm_header.h"

#include <gtest/gtest.h>

namespace fgmcal {
namespace {

TEST(FgmHeader, DecodesDocumentedBitFields) {
  uint8_t b[16] = {0x0C, 0x60, 0xC0, 0x01, 0x00, 0x0A,  // CCSDS, APID 0x460 (FGL)
                   0x12, 0x34, 0x56, 0x78, 0x80, 0x00,  // seconds, subseconds
                   0x85,                                // compressed, configuration 5
                   0x84,                                // filter mode 2 (bits 7-6), mode 1 (bits 3-2)
                   0x8A,                                // range x 8, range y 10
                   0x93};                               // range z 9, rate code 3
  const auto h = FgmHeader::decode(b);
  ASSERT_TRUE(h.has_value());
  EXPECT_EQ(h->apid, 0x460);
  EXPECT_EQ(h->seconds, 0x12345678u);
  EXPECT_EQ(h->subseconds, 0x8000);
  EXPECT_TRUE(h->compressed);
  EXPECT_EQ(h->configuration, 5);
  EXPECT_EQ(h->filter_mode, 2);
  EXPECT_EQ(h->mode, 1);
  EXPECT_EQ(h->range[0], 8);
  EXPECT_EQ(h->range[1], 10);
  EXPECT_EQ(h->range[2], 9);
  EXPECT_EQ(h->rate_code, 3);
  EXPECT_EQ(sample_rate_for(DataType::kFgl, h->rate_code), 32.0);
}

TEST(FgmHeader, IgnoresUnrelatedBits) {
  uint8_t b[16] = {};
  b[13] = 0x33;  // bits 5-4 and 1-0 set: neither filter nor mode
  b[15] = 0x08;  // bit 3: not part of the rate code
  const auto h = FgmHeader::decode(b);
  ASSERT_TRUE(h.has_value());
  EXPECT_EQ(h->filter_mode, 0);
  EXPECT_EQ(h->mode, 0);
  EXPECT_EQ(h->rate_code, 0);
}

TEST(FgmHeader, EncodeDecodeRoundTrip) {
  FgmHeader h;
  h.apid = 0x461;
  h.seconds = 123456789;
  h.subseconds = 777;
  h.filter_mode = 3;
  h.mode = 2;
  h.range[0] = 1;
  h.range[1] = 15;
  h.range[2] = 7;
  h.rate_code = 7;
  uint8_t b[16];
  h.encode(b);
  const auto d = FgmHeader::decode(b);
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->apid, h.apid);
  EXPECT_EQ(d->seconds, h.seconds);
  EXPECT_EQ(d->subseconds, h.subseconds);
  EXPECT_EQ(d->filter_mode, 3);
  EXPECT_EQ(d->mode, 2);
  EXPECT_EQ(d->range[1], 15);
  EXPECT_EQ(d->rate_code, 7);
}

TEST(FgmHeader, WrongSizeIsRejected) {
  uint8_t b[15] = {};
  EXPECT_FALSE(FgmHeader::decode(std::span<const uint8_t>(b, 15)).has_value());
}

TEST(FgmHeader, SampleRatesByDataType) {
  EXPECT_EQ(sample_rate_for(DataType::kFgl, 0), 4.0);
  EXPECT_EQ(sample_rate_for(DataType::kFgl, 7), 512.0);
  EXPECT_EQ(sample_rate_for(DataType::kFgh, 3), 128.0);
  EXPECT_EQ(sample_rate_for(DataType::kFge, 3), 8.0);
  EXPECT_EQ(parse_data_type("FGH"), DataType::kFgh);
  EXPECT_FALSE(parse_data_type("fgx").has_value());
}

}  // namespace
}  // namespace fgmcal
