// The CDF reader and writer: round trips through real files, the leap-second
// arithmetic of TT2000 against values worked out by hand from the definition,
// and hostile files (truncated, wrong magic, every byte flipped) giving errors.
#include "fgmcal/cdf.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "fgmcal/cdf_writer.h"
#include "fgmcal/tt2000.h"

namespace fgmcal::cdf {
namespace {

std::string temp_path(const std::string& leaf) {
  return ::testing::TempDir() + "/cdf_test_" + std::to_string(getpid()) + "_" + leaf;
}

std::vector<uint8_t> slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// A file with a [3] double vector over `n` records, a scalar INT4, a
// non-record-varying CHAR label and attributes of both scopes.
std::string write_sample(const std::string& leaf, int gzip, size_t n) {
  const std::string path = temp_path(leaf);
  auto w = CdfWriter::create(path, {gzip});
  EXPECT_TRUE(w.is_ok());
  CdfWriter& cw = *w.value();
  const int b = cw.add_variable("B", Type::kDouble, {3});
  const int k = cw.add_variable("K", Type::kInt4, {});
  const int lab = cw.add_variable("LAB", Type::kChar, {3}, false, 2);
  cw.global_attribute("Project", {CdfWriter::text("THEMIS"), CdfWriter::text("second")});
  cw.variable_attribute("UNITS", b, CdfWriter::text("nT"));
  cw.variable_attribute("FILLVAL", b, CdfWriter::doubles({-1e31}));
  cw.variable_attribute("FILLVAL", k, CdfWriter::int32s({-2147483647 - 1}));
  // In pieces of uneven size, so records cross several values records.
  std::vector<double> v;
  std::vector<int32_t> kv;
  for (size_t i = 0; i < n; ++i) {
    v.insert(v.end(), {i * 0.5, -static_cast<double>(i), std::nan("")});
    kv.push_back(static_cast<int32_t>(i * 7 - 3));
  }
  for (size_t at = 0; at < n;) {
    const size_t m = std::min<size_t>(n - at, 1 + (at * 7919) % 300000);
    EXPECT_TRUE(cw.append(b, v.data() + 3 * at, m).is_ok());
    EXPECT_TRUE(cw.append(k, kv.data() + at, m).is_ok());
    at += m;
  }
  const char labels[] = "bxbybz";
  EXPECT_TRUE(cw.append(lab, labels, 1).is_ok());
  EXPECT_TRUE(cw.close().is_ok());
  return path;
}

void expect_sample(const CdfFile& f, size_t n) {
  const Variable* b = f.find("B");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->type, 45);
  EXPECT_EQ(b->records, static_cast<int64_t>(n));
  ASSERT_EQ(b->dims, std::vector<int32_t>{3});
  auto vals = f.read(*b);
  ASSERT_TRUE(vals.is_ok()) << vals.status().message();
  ASSERT_EQ(vals.value().elements(), 3 * n);
  for (size_t i = 0; i < n; i += 997) {
    EXPECT_EQ(vals.value().as_double(3 * i), i * 0.5);
    EXPECT_EQ(vals.value().as_double(3 * i + 1), -static_cast<double>(i));
    EXPECT_TRUE(std::isnan(vals.value().as_double(3 * i + 2)));
  }
  auto k = f.read(*f.find("K"));
  ASSERT_TRUE(k.is_ok());
  EXPECT_EQ(k.value().as_int64(n - 1), static_cast<int64_t>((n - 1) * 7 - 3));
  const Variable* lab = f.find("LAB");
  ASSERT_NE(lab, nullptr);
  EXPECT_FALSE(lab->record_varying);
  auto l = f.read(*lab);
  ASSERT_TRUE(l.is_ok());
  EXPECT_EQ(std::string(l.value().bytes.begin(), l.value().bytes.end()), "bxbybz");
  EXPECT_EQ(f.global_text("Project"), "THEMIS");
  EXPECT_EQ(f.var_attr(*b, "UNITS")->text(), "nT");
  EXPECT_EQ(f.var_attr(*b, "FILLVAL")->number(), -1e31);
  EXPECT_EQ(f.var_attr(*f.find("K"), "FILLVAL")->number(), -2147483648.0);
  EXPECT_FALSE(f.var_attr(*lab, "UNITS").has_value());
}

TEST(CdfWriter, PlainFileReadsBackEveryValueAndAttribute) {
  const size_t n = 700001;  // > one 4 MiB block of B
  const std::string p = write_sample("plain.cdf", 0, n);
  auto f = CdfFile::open(p);
  ASSERT_TRUE(f.is_ok()) << f.status().message();
  EXPECT_EQ(f.value().version(), 3);
  EXPECT_FALSE(f.value().big_endian());
  expect_sample(f.value(), n);
  std::remove(p.c_str());
}

TEST(CdfWriter, GzipVariablesReadBack) {
  const std::string p = write_sample("gzip.cdf", 6, 200000);
  auto f = CdfFile::open(p);
  ASSERT_TRUE(f.is_ok()) << f.status().message();
  expect_sample(f.value(), 200000);
  std::remove(p.c_str());
}

TEST(CdfWriter, NothingIsLeftUnderThePathWithoutClose) {
  const std::string p = temp_path("abandoned.cdf");
  {
    auto w = CdfWriter::create(p, {});
    ASSERT_TRUE(w.is_ok());
    const int b = w.value()->add_variable("B", Type::kDouble, {});
    const double x = 1;
    ASSERT_TRUE(w.value()->append(b, &x, 1).is_ok());
  }
  EXPECT_NE(access(p.c_str(), F_OK), 0);
  EXPECT_NE(access((p + ".part").c_str(), F_OK), 0);
}

TEST(CdfReader, RefusesWrongMagicAndTruncation) {
  const std::string p = write_sample("trunc.cdf", 0, 1000);
  std::vector<uint8_t> bytes = slurp(p);
  std::remove(p.c_str());
  auto bad = bytes;
  bad[0] = 0x12;
  auto r = CdfFile::parse(bad, "x.cdf");
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("x.cdf: not a CDF file (magic 12F30001)"), std::string::npos);
  // Cut anywhere: an error from parse or from read, never a crash or a short value.
  for (size_t cut : {size_t{4}, size_t{100}, size_t{330}, bytes.size() / 2, bytes.size() - 1}) {
    std::vector<uint8_t> t(bytes.begin(), bytes.begin() + static_cast<ptrdiff_t>(cut));
    auto f = CdfFile::parse(t, "cut.cdf");
    bool failed = !f.is_ok();
    if (f.is_ok())
      for (const Variable& v : f.value().variables()) failed = failed || !f.value().read(v).is_ok();
    EXPECT_TRUE(failed) << "cut at " << cut;
  }
}

TEST(CdfReader, EveryFlippedByteGivesAValueOrAnError) {
  const std::string p = write_sample("flip.cdf", 1, 50);
  const std::vector<uint8_t> bytes = slurp(p);
  std::remove(p.c_str());
  size_t errors = 0;
  for (size_t i = 0; i < bytes.size(); ++i) {
    auto t = bytes;
    t[i] ^= 0xA5;
    auto f = CdfFile::parse(t, "flip.cdf");
    if (!f.is_ok()) {
      ++errors;
      EXPECT_EQ(f.status().message().rfind("flip.cdf: ", 0), 0u);
      continue;
    }
    for (const Variable& v : f.value().variables()) {
      auto r = f.value().read(v);
      if (r.is_ok()) {
        EXPECT_EQ(r.value().bytes.size(), v.record_bytes() * static_cast<uint64_t>(v.record_varying ? v.records : 1));
      }
    }
  }
  EXPECT_GT(errors, bytes.size() / 10);
}

// issue 37: a variable the reader cannot decode made open() fail for the
// whole file; now open() lists it and read() of that one variable fails.
TEST(CdfReader, AColumnMajorArrayOfTwoVaryingDimensionsIsRefusedWhenRead) {
  const std::string p = temp_path("colmajor.cdf");
  const double bv[6] = {1.5, -2.0, 3.25, 4.0, 5.5, -6.0};
  const int32_t mv[12] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  {
    auto w = CdfWriter::create(p, {});
    ASSERT_TRUE(w.is_ok());
    CdfWriter& cw = *w.value();
    const int b = cw.add_variable("B", Type::kDouble, {3});
    const int m = cw.add_variable("M", Type::kInt4, {2, 3});
    cw.variable_attribute("UNITS", m, CdfWriter::text("counts"));
    ASSERT_TRUE(cw.append(b, bv, 2).is_ok());
    ASSERT_TRUE(cw.append(m, mv, 2).is_ok());
    ASSERT_TRUE(cw.close().is_ok());
  }
  std::vector<uint8_t> bytes = slurp(p);
  std::remove(p.c_str());
  ASSERT_EQ(bytes[43], 3);  // v3 CDR Flags (record at 8, field at 32, big-endian): row-major, single-file
  bytes[43] = 2;            // column-major: B's one dimension reads the same, M's two cannot
  auto f = CdfFile::parse(bytes, "cm.cdf");
  ASSERT_TRUE(f.is_ok()) << f.status().message();
  EXPECT_FALSE(f.value().row_major());
  const Variable* m = f.value().find("M");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->dims, (std::vector<int32_t>{2, 3}));
  EXPECT_EQ(m->records, 2);
  EXPECT_EQ(f.value().var_attr(*m, "UNITS")->text(), "counts");
  auto mr = f.value().read(*m);
  ASSERT_FALSE(mr.is_ok());
  EXPECT_EQ(mr.status().message(), "cm.cdf: M: column-major with 2 varying dimensions: not supported");
  auto br = f.value().read(*f.value().find("B"));
  ASSERT_TRUE(br.is_ok()) << br.status().message();
  ASSERT_EQ(br.value().elements(), 6u);
  for (size_t k = 0; k < 6; ++k) EXPECT_EQ(br.value().as_double(k), bv[k]);
}

TEST(CdfReader, AVariableCompressedOtherThanByGzipIsRefusedWhenRead) {
  const std::string p = write_sample("rle.cdf", 6, 100);
  std::vector<uint8_t> bytes = slurp(p);
  std::remove(p.c_str());
  // The first CPR (v3: size 28, type 11): GZIP (5) -> RLE (1).
  const uint8_t cpr[12] = {0, 0, 0, 0, 0, 0, 0, 28, 0, 0, 0, 11};
  auto at = std::search(bytes.begin(), bytes.end(), std::begin(cpr), std::end(cpr));
  ASSERT_NE(at, bytes.end());
  at[15] = 1;
  auto f = CdfFile::parse(bytes, "rle.cdf");
  ASSERT_TRUE(f.is_ok()) << f.status().message();
  int refused = 0;
  for (const Variable& v : f.value().variables()) {
    auto r = f.value().read(v);
    if (r.is_ok()) continue;
    ++refused;
    EXPECT_EQ(r.status().message(), "rle.cdf: " + v.name + ": compression type 1 not supported (only GZIP, 5)");
  }
  EXPECT_EQ(refused, 1);
}

TEST(Tt2000, MatchesTheDefinitionAcrossLeapSeconds) {
  // 2017-01-01T00:00:00Z: 6210 days after 2000-01-01, - 12 h, + 37 s + 32.184 s.
  EXPECT_EQ(tt2000_from_unix(1483228800.0), (6210LL * 86400 - 43200 + 37) * 1000000000 + 32184000000);
  // J2000 itself: 2000-01-01T11:58:55.816 UTC.
  EXPECT_NEAR(static_cast<double>(tt2000_from_unix(946727935.816)), 0.0, 100.0);  // the double is 60 ns off
  // The leap second at the end of 2008-12-31: one unix second apart, two TT2000 seconds.
  EXPECT_EQ(tt2000_from_unix(1230768000.0) - tt2000_from_unix(1230767999.0), 2000000000);
  EXPECT_EQ(tt2000_from_unix(1230767999.0) - tt2000_from_unix(1230767998.0), 1000000000);
  EXPECT_EQ(tai_minus_utc(1204243200), 33);  // 2008-03-01
  EXPECT_EQ(tai_minus_utc(1483228799), 36);
  EXPECT_EQ(tai_minus_utc(1800000000), 37);
  EXPECT_EQ(tt2000_from_unix(std::nan("")), kTt2000Fill);
  EXPECT_EQ(tt2000_from_unix(0.0), kTt2000Fill);  // before the table
  for (double t : {1204243200.25, 1483228800.5, 1.7e9 + 0.125})
    EXPECT_DOUBLE_EQ(unix_from_tt2000(tt2000_from_unix(t)), t);
}

}  // namespace
}  // namespace fgmcal::cdf
