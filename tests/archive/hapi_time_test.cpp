// HAPI time parsing and formatting (section 3.7.6). Expected values are unix
// microseconds computed independently (Python calendar.timegm).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "fgmcal/hapi.h"

namespace fgmcal {
namespace {

constexpr int64_t k20270115T080001 = 1800000001000000;

TEST(HapiTime, AcceptsEveryRestrictedIsoForm) {
  EXPECT_EQ(parse_hapi_time("2027-01-15T08:00:01Z"), k20270115T080001);
  EXPECT_EQ(parse_hapi_time("2027-01-15T08:00:01.000Z"), k20270115T080001);
  EXPECT_EQ(parse_hapi_time("2027-015T08:00:01Z"), k20270115T080001);   // day of year
  EXPECT_EQ(parse_hapi_time("2027-01-15T08:00:01"), k20270115T080001);  // no Z: still UTC
  EXPECT_EQ(parse_hapi_time("2027-01-15T08:00:01.5Z"), k20270115T080001 + 500000);
  EXPECT_EQ(parse_hapi_time("2027-01-15T08Z"), k20270115T080001 - 1000000);
  EXPECT_EQ(parse_hapi_time("2027-01-15T08:00Z"), k20270115T080001 - 1000000);
  EXPECT_EQ(parse_hapi_time("2016-02-29Z"), 1456704000000000);
  EXPECT_EQ(parse_hapi_time("2016-366Z"), 1483142400000000);  // leap year: day 366 = Dec 31
  EXPECT_EQ(parse_hapi_time("2016-12-31T24:00:00Z"), 1483228800000000);
  EXPECT_EQ(parse_hapi_time("1999Z"), 915148800000000);
  EXPECT_EQ(parse_hapi_time("1999-02Z"), 917827200000000);
  EXPECT_EQ(parse_hapi_time("2016-01-01T00:00.000Z"), 1451606400000000);  // the spec's own hh:mm.fff example
}

TEST(HapiTime, DigitsBeyondTheMicrosecondRoundUp) {
  EXPECT_EQ(parse_hapi_time("2027-01-15T08:00:01.0000001Z"), k20270115T080001 + 1);
  EXPECT_EQ(parse_hapi_time("2027-01-15T08:00:01.999999999Z"), k20270115T080001 + 1000000);
  EXPECT_EQ(parse_hapi_time("2027-01-15T08:00:01.123456000Z"), k20270115T080001 + 123456);
}

TEST(HapiTime, RefusesWhatIsNotAValidTime) {
  for (const char* bad :
       {"", "Z", "yesterday", "2027-13-01Z", "2027-02-29Z", "2015-366Z", "2027-000Z", "2027-01-15T25:00:00Z",
        "2027-01-15T24:00:01Z", "2027-01-15T08:60:00Z", "2027-01-15T08:00:61Z", "2027-01-15 08:00:00Z", "2027-1-15Z",
        "27-01-15Z", "2027-01-15T08:00:01.Z", "2027-01-15T8:00Z", "2027-01-15T08:00:01+01:00", "2027-01-15TZ",
        "2027-01-15T08:00:01ZZ"}) {
    EXPECT_FALSE(parse_hapi_time(bad).has_value()) << bad;
  }
}

// The text one formatter writes for `us` (its caches carried from call to call).
std::string formatted(HapiTimeFormatter& f, int64_t us) {
  char b[HapiTimeFormatter::kLength];
  f.format(us, b);
  return std::string(b, sizeof b);
}

TEST(HapiTime, FormatsOneLengthEverywhere) {
  HapiTimeFormatter f;
  auto s = [&](int64_t us) { return formatted(f, us); };
  EXPECT_EQ(s(k20270115T080001 + 7813), "2027-01-15T08:00:01.007813Z");
  EXPECT_EQ(s(1483228800000000 - 1), "2016-12-31T23:59:59.999999Z");  // the day cache turns over
  EXPECT_EQ(s(1483228800000000), "2017-01-01T00:00:00.000000Z");
  EXPECT_EQ(s(-1), "1969-12-31T23:59:59.999999Z");
  EXPECT_EQ(s(0), "1970-01-01T00:00:00.000000Z");
  for (int64_t us : {int64_t{0}, k20270115T080001 + 123457, int64_t{1456704000000000}}) {
    EXPECT_EQ(parse_hapi_time(s(us)), us);  // what we write, we read back
  }
}

TEST(HapiTime, TheCachedSecondTurnsOverAndBack) {
  HapiTimeFormatter f;
  auto s = [&](int64_t us) { return formatted(f, us); };
  EXPECT_EQ(s(k20270115T080001 + 999999), "2027-01-15T08:00:01.999999Z");
  EXPECT_EQ(s(k20270115T080001 + 1000000), "2027-01-15T08:00:02.000000Z");  // the next second
  EXPECT_EQ(s(k20270115T080001 + 5), "2027-01-15T08:00:01.000005Z");        // and back
  EXPECT_EQ(s(k20270115T080001 + 5 + 86400000000), "2027-01-16T08:00:01.000005Z");  // same clock, next day
  EXPECT_EQ(s(-999999), "1969-12-31T23:59:59.000001Z");
  EXPECT_EQ(s(-1000000), "1969-12-31T23:59:59.000000Z");
  EXPECT_EQ(s(-1000001), "1969-12-31T23:59:58.999999Z");
}

TEST(HapiTime, SampleTimeIsStartPlusIOverRateRounded) {
  EXPECT_EQ(sample_time_us(1800000001.0, 128.0, 1), k20270115T080001 + 7813);  // 7812.5 rounds up
  EXPECT_EQ(sample_time_us(1800000001.0, 128.0, 128), k20270115T080001 + 1000000);
  EXPECT_EQ(sample_time_us(-1800.0, 128.0, 1), -1800000000 + 7812);  // -1799992187.5: away from zero
}

// The wire contract's definition, written here with the C library's llround.
int64_t definition_us(double t0, double rate, uint32_t i) {
  return std::llround((t0 + i / rate) * 1e6);
}

// The frames a binary response meets: the mission's rates, starts on and off
// the microsecond, before 1970, across a second, a midnight and a year, and
// beyond what a double holds exactly.
struct FrameRun {
  double t0, rate;
  uint32_t i0, n;
};
const std::vector<FrameRun> kRuns = {
    {1800000001.0, 128.0, 0, 1},          {1800000001.0, 128.0, 0, 1024},      {1800000000.9999999, 128.0, 7, 300},
    {1799971199.99, 16.0, 0, 513},        {1483228799.5, 8192.0, 100, 9000},   {-1800.0, 128.0, 0, 257},
    {-0.25, 4.0, 0, 9},                   {1800000123.4567891, 4.0, 4000000, 256}, {1800000001.0, 2.5, 3, 255},
    {1800000001.0078125, 1.0 / 3.0, 0, 40},
    // across 2^53 us (year 2255), where a double stops holding every microsecond
    {9007199254.0, 128.0, 0, 300},        {9.1e9, 128.0, 0, 300},              {-9.1e9, 128.0, 0, 300}};

TEST(HapiTime, SampleTimeRoundsHalvesAsLlroundDoes) {
  std::mt19937_64 rng(7);
  for (const FrameRun& r : kRuns)
    for (uint32_t k = 0; k < r.n; ++k) ASSERT_EQ(sample_time_us(r.t0, r.rate, r.i0 + k), definition_us(r.t0, r.rate, r.i0 + k));
  // Random starts, half of them an exact half microsecond away from an integer.
  std::uniform_real_distribution<double> start(-2e9, 4e9);
  for (int k = 0; k < 200000; ++k) {
    double t0 = start(rng);
    if (k % 2) t0 = (std::floor(t0 * 1e6) + 0.5) / 1e6;
    const auto i = static_cast<uint32_t>(rng() % 5000000);
    ASSERT_EQ(sample_time_us(t0, 128.0, i), definition_us(t0, 128.0, i)) << t0 << " " << i;
  }
}

// `us` as the C library writes it: gmtime_r, then the microseconds.
std::string libc_text(int64_t us) {
  int64_t sec = us / 1000000, micro = us % 1000000;
  if (micro < 0) {
    micro += 1000000;
    --sec;
  }
  const auto t = static_cast<time_t>(sec);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[96];
  std::snprintf(b, sizeof b, "%04d-%02d-%02dT%02d:%02d:%02d.%06dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(micro));
  return b;
}

TEST(HapiTime, ATimeBeyondInt64IsWhatLlroundGivesAndFormats) {
  // A frame with an absurd rate (the archive stores any positive one):
  // no undefined cast, the value glibc's llround gives on x86-64.
  EXPECT_EQ(sample_time_us(1800000000.0, 1e-300, 1), INT64_MIN);
  HapiTimeFormatter f;
  char rec[2 * HapiTimeFormatter::kLength];
  f.format_samples(1800000000.0, 1e-300, 0, 2, rec, HapiTimeFormatter::kLength);
  EXPECT_EQ(std::string(rec, HapiTimeFormatter::kLength), libc_text(definition_us(1800000000.0, 1e-300, 0)));
  EXPECT_EQ(std::string(rec + HapiTimeFormatter::kLength, 4), "0000");  // year clamped, still 27 characters
}

TEST(HapiTime, EveryMicrosecondOfASecondIsWrittenAsTheCLibraryWritesIt) {
  // A million samples a second from a whole second: each fraction once, in
  // the stream's path and in format()'s.
  constexpr uint32_t kN = 1000000;
  HapiTimeFormatter stream, one;
  std::vector<char> out(size_t{kN} * HapiTimeFormatter::kLength);
  stream.format_samples(1800000001.0, 1e6, 0, kN, out.data(), HapiTimeFormatter::kLength);
  char b[32];
  for (uint32_t m = 0; m < kN; ++m) {
    std::snprintf(b, sizeof b, "2027-01-15T08:00:01.%06uZ", m);
    ASSERT_EQ(std::string(out.data() + size_t{m} * HapiTimeFormatter::kLength, HapiTimeFormatter::kLength), b);
    ASSERT_EQ(formatted(one, k20270115T080001 + m), b);
  }
}

TEST(HapiTime, AFarTimeKeepsItsClockAndFractionUnderAClampedYear) {
  // Year 38000 (1.2e18 us, where a double's spacing is 256 us): the year is
  // written 9999, what follows it is the C library's.
  HapiTimeFormatter f;
  constexpr uint32_t kN = 3000;
  std::vector<char> out(size_t{kN} * HapiTimeFormatter::kLength);
  f.format_samples(1.2e12, 128.0, 0, kN, out.data(), HapiTimeFormatter::kLength);
  for (uint32_t k = 0; k < kN; ++k) {
    const std::string libc = libc_text(definition_us(1.2e12, 128.0, k));
    const std::string got(out.data() + size_t{k} * HapiTimeFormatter::kLength, HapiTimeFormatter::kLength);
    ASSERT_EQ(got.substr(0, 4), "9999");
    ASSERT_EQ(got.substr(4), libc.substr(libc.size() - 23)) << "sample " << k;
  }
}

TEST(HapiTime, FormatSamplesWritesEachSampleTimeIntoItsRecordOnly) {
  constexpr size_t kStride = 59;  // a binary record of Time, B, flags, cal_version
  HapiTimeFormatter f;
  for (const FrameRun& r : kRuns) {
    std::vector<char> out(r.n * kStride + 64, '#');
    f.format_samples(r.t0, r.rate, r.i0, r.n, out.data(), kStride);
    for (uint32_t k = 0; k < r.n; ++k) {
      const char* rec = out.data() + k * kStride;
      ASSERT_EQ(std::string(rec, HapiTimeFormatter::kLength), libc_text(definition_us(r.t0, r.rate, r.i0 + k)))
          << "t0 " << r.t0 << " rate " << r.rate << " sample " << r.i0 + k;
      ASSERT_EQ(std::string(rec + HapiTimeFormatter::kLength, kStride - HapiTimeFormatter::kLength),
                std::string(kStride - HapiTimeFormatter::kLength, '#'));  // the values' bytes are not touched
    }
    EXPECT_EQ(std::string(out.data() + r.n * kStride, 64), std::string(64, '#'));
  }
}

}  // namespace
}  // namespace fgmcal
