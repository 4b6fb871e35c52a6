#include "fgmcal/csv_samples.h"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

namespace fgmcal {
namespace {

Result<std::unique_ptr<CsvSampleReader>> reader(const std::string& text, double rate = 0.0, int probe = -1) {
  return CsvSampleReader::from_stream(std::make_unique<std::istringstream>(text), "raw.csv", CsvDefaults{rate, probe});
}

std::string first_error(const std::string& text, double rate = 0.0, int probe = -1) {
  auto r = reader(text, rate, probe);
  if (!r.is_ok()) return r.status().message();
  std::vector<CsvSample> v;
  auto n = r.value()->read(v, 100);
  return n.is_ok() ? std::string("no error") : n.status().message();
}

TEST(CsvSamples, ReadsColumnsByNameWithDefaults) {
  auto r = reader("b3,time,b1,b2,extra\r\n3,100.5,1,2,zz\r\n\r\n-3,1.7e9,-1,-2,\r\n", 4.0);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  std::vector<CsvSample> v;
  auto n = r.value()->read(v, 10);
  ASSERT_TRUE(n.is_ok()) << n.status().message();
  ASSERT_EQ(n.value(), 2u);
  EXPECT_EQ(v[0].time, 100.5);
  EXPECT_EQ(v[0].b[0], 1);
  EXPECT_EQ(v[0].b[2], 3);
  EXPECT_EQ(v[1].b[1], -2);
  EXPECT_EQ(v[0].params.type, DataType::kFgl);
  EXPECT_EQ(v[0].params.rate_hz, 4.0);
  EXPECT_EQ(v[0].params.range[2], 8);
  EXPECT_EQ(v[0].params.mode, 0);
  EXPECT_EQ(v[0].params.spin_period, 0.0);
}

TEST(CsvSamples, EmptyOrNanCountIsAMissingSampleNotAnError) {
  auto r = reader("time,b1,b2,b3\n1,1,,3\n2,1,2,NaN\n3,nan,2,3\n4,1,2,3\n", 4.0);
  ASSERT_TRUE(r.is_ok());
  std::vector<CsvSample> v;
  auto n = r.value()->read(v, 10);
  ASSERT_TRUE(n.is_ok()) << n.status().message();
  ASSERT_EQ(n.value(), 4u);
  EXPECT_TRUE(v[0].missing);
  EXPECT_EQ(v[0].b[1], 0);
  EXPECT_EQ(v[0].b[2], 3);
  EXPECT_TRUE(v[1].missing);
  EXPECT_TRUE(v[2].missing);
  EXPECT_FALSE(v[3].missing);
  // Anything else that is not a count still stops the run.
  EXPECT_EQ(first_error("time,b1,b2,b3\n1,1,2,inf\n", 4.0), "raw.csv:2: column 'b3': not an integer count 'inf'");
}

TEST(CsvSamples, OptionalColumns) {
  auto r = reader(
      "time,b1,b2,b3,datatype,rate_hz,range,mode,filter,spin_period\n"
      "2007-03-01T00:00:00Z,1,2,3,fgh,,7,1,2,3.1\n"
      "1,1,2,3,fge,,,,,0\n"
      "1,1,2,3,fgl,16,,,,\n");
  ASSERT_TRUE(r.is_ok());
  std::vector<CsvSample> v;
  ASSERT_EQ(r.value()->read(v, 10).value(), 3u);
  EXPECT_EQ(v[0].time, 1172707200.0);
  EXPECT_EQ(v[0].params.type, DataType::kFgh);
  EXPECT_EQ(v[0].params.rate_hz, 128.0);
  EXPECT_EQ(v[0].params.range[0], 7);
  EXPECT_EQ(v[0].params.mode, 1);
  EXPECT_EQ(v[0].params.filter, 2);
  EXPECT_EQ(v[0].params.spin_period, 3.1);
  EXPECT_EQ(v[1].params.rate_hz, 8.0);
  EXPECT_EQ(v[2].params.rate_hz, 16.0);
}

TEST(CsvSamples, ErrorsNameTheRowAndColumn) {
  EXPECT_EQ(first_error("time,b1,b2\n"), "raw.csv:1: header lacks required column 'b3' (need time,b1,b2,b3)");
  EXPECT_EQ(first_error(""), "raw.csv: empty input (no header row)");
  EXPECT_EQ(first_error("time,b1,b2,b3,b1\n"), "raw.csv:1: column 'b1' appears twice");
  const std::string h = "time,b1,b2,b3,datatype,rate_hz,range,mode,filter,spin_period\n";
  const std::string ok = "1,1,2,3,fgl,4,8,0,0,\n";
  EXPECT_EQ(first_error(h + ok + "1,1,2\n"), "raw.csv:3: expected 10 fields, found 3");
  EXPECT_EQ(first_error(h + ok + "x,1,2,3,,4,,,,\n"), "raw.csv:3: column 'time': not a unix time or ISO time 'x'");
  EXPECT_EQ(first_error(h + "nan,1,2,3,,4,,,,\n"), "raw.csv:2: column 'time': not finite 'nan'");
  EXPECT_EQ(first_error(h + "1,1.5,2,3,,4,,,,\n"), "raw.csv:2: column 'b1': not an integral count '1.5'");
  EXPECT_EQ(first_error(h + "1,x,2,3,,4,,,,\n"), "raw.csv:2: column 'b1': not an integer count 'x'");
  EXPECT_EQ(first_error(h + "1,1,2,9999999999,,4,,,,\n"),
            "raw.csv:2: column 'b3': count out of int32 range '9999999999'");
  EXPECT_EQ(first_error(h + "1,1,2,3,fgx,4,,,,\n"), "raw.csv:2: column 'datatype': not fgl, fgh or fge 'fgx'");
  EXPECT_EQ(first_error(h + "1,1,2,3,,-4,,,,\n"), "raw.csv:2: column 'rate_hz': not a rate > 0 Hz '-4'");
  EXPECT_EQ(first_error(h + "1,1,2,3,,,,,,\n"),
            "raw.csv:2: no sample rate for fgl data (give a rate_hz column value or --rate)");
  EXPECT_EQ(first_error(h + "1,1,2,3,,4,16,,,\n"), "raw.csv:2: column 'range': not an integer 0..15 '16'");
  EXPECT_EQ(first_error(h + "1,1,2,3,,4,,4,,\n"), "raw.csv:2: column 'mode': not an integer 0..3 '4'");
  EXPECT_EQ(first_error(h + "1,1,2,3,,4,,,-1,\n"), "raw.csv:2: column 'filter': not an integer 0..3 '-1'");
  EXPECT_EQ(first_error(h + "1,1,2,3,,4,,,,-3\n"),
            "raw.csv:2: column 'spin_period': not a spin period of 0.5..60 s (0 or empty: the cal record's) '-3'");
  // Finite but absurd (it made the filter factor infinite: found by fuzz_raw_frame's invariants).
  EXPECT_EQ(first_error(h + "1,1,2,3,,4,,,,1e-308\n"),
            "raw.csv:2: column 'spin_period': not a spin period of 0.5..60 s (0 or empty: the cal record's) '1e-308'");
}

TEST(CsvSamples, TheSunPulseColumnIsThePhaseReferenceOrNone) {
  auto r = reader("time,b1,b2,b3,sun_pulse_time\n100.5,1,2,3,99.25\n101,1,2,3,\n102,1,2,3,NaN\n103,1,2,3,104\n", 4.0);
  ASSERT_TRUE(r.is_ok());
  std::vector<CsvSample> v;
  ASSERT_TRUE(r.value()->read(v, 10).is_ok());
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[0].sun_pulse_time, 99.25);
  EXPECT_TRUE(std::isnan(v[1].sun_pulse_time));  // empty: no phase reference
  EXPECT_TRUE(std::isnan(v[2].sun_pulse_time));
  EXPECT_EQ(v[3].sun_pulse_time, 104.0);  // a later pulse of the same sequence serves as well
  EXPECT_EQ(first_error("time,b1,b2,b3,sun_pulse_time\n1,1,2,3,soon\n", 4.0),
            "raw.csv:2: column 'sun_pulse_time': not a unix time 'soon'");
  EXPECT_EQ(first_error("time,b1,b2,b3,sun_pulse_time\n1,1,2,3,inf\n", 4.0),
            "raw.csv:2: column 'sun_pulse_time': not a unix time 'inf'");
  // Without the column every row has none.
  auto plain = reader("time,b1,b2,b3\n1,1,2,3\n", 4.0);
  std::vector<CsvSample> w;
  ASSERT_TRUE(plain.value()->read(w, 10).is_ok());
  EXPECT_TRUE(std::isnan(w[0].sun_pulse_time));
}

// Regression (found by fuzz_csv): a required column beyond the 64th read past
// the field array. Wide headers work up to kMaxColumns and are refused beyond.
TEST(CsvSamples, WideHeadersAreBoundedAndRequiredColumnsMayComeLast) {
  std::string header, row;
  for (int i = 0; i < 100; ++i) {
    header.append("x").append(std::to_string(i)).append(",");  // append: GCC 12 -Wrestrict false positive
    row.append("0,");
  }
  auto r = reader(header + "time,b1,b2,b3\n" + row + "5,1,2,3\n", 4.0);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  std::vector<CsvSample> v;
  ASSERT_EQ(r.value()->read(v, 10).value(), 1u);
  EXPECT_EQ(v[0].time, 5.0);
  EXPECT_EQ(v[0].b[2], 3);
  std::string wide;
  for (int i = 0; i < 300; ++i) wide.append("c").append(std::to_string(i)).append(",");
  EXPECT_EQ(first_error(wide + "time,b1,b2,b3\n"), "raw.csv:1: header has 304 columns; at most 256 are supported");
}

TEST(CsvSamples, GoodRowsBeforeABadOneAreDelivered) {
  auto r = reader("time,b1,b2,b3\n1,1,1,1\n2,2,2,2\n3,x,3,3\n", 4.0);
  ASSERT_TRUE(r.is_ok());
  std::vector<CsvSample> v;
  EXPECT_EQ(r.value()->read(v, 2).value(), 2u);
  auto e = r.value()->read(v, 2);
  ASSERT_FALSE(e.is_ok());
  EXPECT_EQ(e.status().message(), "raw.csv:4: column 'b1': not an integer count 'x'");
}

TEST(CsvSamples, AcceptsWhatNumpyWritesAndAnyHeaderCase) {
  // np.savetxt writes counts as floats; header names in any case.
  auto r = reader("TIME,B1,b2,B3,DataType\n1.7e9,-9.440000000000000000e+03,2.0e+00,3,FGL\n", 4.0);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  std::vector<CsvSample> v;
  auto n = r.value()->read(v, 10);
  ASSERT_TRUE(n.is_ok()) << n.status().message();
  ASSERT_EQ(n.value(), 1u);
  EXPECT_EQ(v[0].b[0], -9440);
  EXPECT_EQ(v[0].b[1], 2);
  EXPECT_EQ(v[0].b[2], 3);
}

TEST(CsvSamples, TimesInOtherUnitsAreRefusedWithWhatTheyLookLike) {
  const std::string h = "time,b1,b2,b3\n";
  EXPECT_EQ(first_error(h + "1.7e12,1,2,3\n", 4.0),
            "raw.csv:2: column 'time': is not unix seconds (beyond the year 5000); it looks like milliseconds: "
            "convert the column to unix seconds UTC '1.7e12'");
  EXPECT_NE(first_error(h + "1.7e15,1,2,3\n", 4.0).find("looks like microseconds"), std::string::npos);
  // A TT2000 value (ns since J2000) from a CDF file.
  EXPECT_NE(first_error(h + "7.8e17,1,2,3\n", 4.0).find("looks like nanoseconds (CDF TT2000"), std::string::npos);
  EXPECT_EQ(first_error(h + "1.7e9,1,2,3\n", 4.0), "no error");
}

TEST(CsvSamples, AProbeColumnMustMatchTheCalFile) {
  const std::string h = "time,b1,b2,b3,probe\n";
  EXPECT_EQ(first_error(h + "1.7e9,1,2,3,tha\n", 4.0, 0), "no error");
  EXPECT_EQ(first_error(h + "1.7e9,1,2,3,thb\n", 4.0, 0),
            "raw.csv:2: column 'probe': differs from the cal file's probe tha: 'thb'");
  EXPECT_EQ(first_error(h + "1.7e9,1,2,3,thz\n", 4.0, 0), "raw.csv:2: column 'probe': not tha..the 'thz'");
}

// Rows numbered so that every row says where it belongs: its time is its
// index, b1 the index modulo 100000, b2 a function of it.
std::string numbered_rows(size_t n) {
  std::string text = "time,b1,b2,b3,datatype\n";
  for (size_t i = 0; i < n; ++i)
    text += std::to_string(i) + ".5," + std::to_string(i % 100000) + "," + std::to_string(-static_cast<long>(i % 777)) +
            ",7," + (i % 1000 == 999 ? "fgh" : "fgl") + "\n";
  return text;
}

TEST(CsvSamples, LargeInputsComeBackInOrderAcrossBlocksAndHalves) {
  // ~10 MB: more than two 4 MiB blocks, so lines straddle block ends, and
  // reads of 16384 rows are parsed in two halves.
  const size_t n = 400000;
  auto r = reader(numbered_rows(n), 4.0);
  ASSERT_TRUE(r.is_ok());
  std::vector<CsvSample> v;
  v.reserve(n);
  size_t reads = 0;
  while (true) {
    auto got = r.value()->read(v, 16384);
    ASSERT_TRUE(got.is_ok()) << got.status().message();
    if (got.value() == 0) break;
    ++reads;
  }
  ASSERT_EQ(v.size(), n);
  EXPECT_GT(reads, n / 16384);
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ(v[i].time, static_cast<double>(i) + 0.5) << i;
    ASSERT_EQ(v[i].b[0], static_cast<int32_t>(i % 100000)) << i;
    ASSERT_EQ(v[i].b[1], -static_cast<int32_t>(i % 777)) << i;
    ASSERT_EQ(v[i].params.type, i % 1000 == 999 ? DataType::kFgh : DataType::kFgl) << i;
  }
  EXPECT_EQ(r.value()->line(), n + 1);
}

TEST(CsvSamples, AnErrorInTheSecondHalfOfARead) {
  // 5000 rows read at once; row 4000 (line 4002) is bad, and a later one too: the first is reported.
  std::string text = numbered_rows(5000);
  const size_t at = text.find("\n3999.5,") + 1, later = text.find("\n4500.5,") + 1;
  text.replace(later, 6, "x500.5");
  text.replace(at, 6, "3999.y");
  auto r = reader(text, 4.0);
  ASSERT_TRUE(r.is_ok());
  std::vector<CsvSample> v;
  auto got = r.value()->read(v, 5000);
  ASSERT_FALSE(got.is_ok());
  EXPECT_EQ(got.status().message().rfind("raw.csv:4001: column 'time'", 0), 0u) << got.status().message();
  EXPECT_TRUE(v.empty());  // nothing appended from a read that failed
}

TEST(CsvSamples, LastLineWithoutLineEndAndBlankLinesAreCounted) {
  auto r = reader("time,b1,b2,b3\n\n1,1,2,3\n   \n2,4,5,6", 4.0);
  ASSERT_TRUE(r.is_ok());
  std::vector<CsvSample> v;
  auto got = r.value()->read(v, 10);
  ASSERT_TRUE(got.is_ok());
  ASSERT_EQ(got.value(), 2u);
  EXPECT_EQ(v[1].b[2], 6);
  EXPECT_EQ(r.value()->line(), 5u);
  EXPECT_EQ(r.value()->read(v, 10).value(), 0u);
}

TEST(CsvSamples, FindAheadSeesTheNextSampleOfATypeWithoutConsumingIt) {
  const std::string path = ::testing::TempDir() + "/find_ahead.csv";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("time,b1,b2,b3,datatype\n1,1,1,1,fgl\n2,2,2,2,fgl\n3,,3,3,fgh\n4,4,4,4,fgl\n5,5,5,5,fgh\n", f);
    std::fclose(f);
  }
  auto r = CsvSampleReader::open(path, CsvDefaults{4.0, -1});
  ASSERT_TRUE(r.is_ok());
  std::vector<CsvSample> v;
  ASSERT_EQ(r.value()->read(v, 2).value(), 2u);
  CsvSample next;
  auto found = r.value()->find_ahead(DataType::kFgh, &next);
  ASSERT_TRUE(found.is_ok()) << found.status().message();
  EXPECT_TRUE(found.value());
  EXPECT_EQ(next.time, 5.0);  // the FGH row at 3 misses a count: not a sample of the series
  EXPECT_FALSE(r.value()->find_ahead(DataType::kFge, &next).value());
  ASSERT_EQ(r.value()->read(v, 10).value(), 3u);  // nothing was consumed
  EXPECT_EQ(v[2].time, 3.0);
  EXPECT_EQ(v[4].time, 5.0);
  // A stream cannot be reopened: an error, not a guess.
  auto s = reader("time,b1,b2,b3\n1,1,2,3\n", 4.0);
  EXPECT_FALSE(s.value()->find_ahead(DataType::kFgh, &next).is_ok());
  std::remove(path.c_str());
}

}  // namespace
}  // namespace fgmcal
