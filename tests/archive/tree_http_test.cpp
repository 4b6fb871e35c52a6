// The RFC 9110 pieces of the tree at /themis/ (details/tree_files.h), against
// the RFC's own examples and values worked out by hand.
#include <gtest/gtest.h>

#include "details/tree_files.h"

namespace fgmcal::details {
namespace {

TEST(TreeHttp, DatesInTheThreeForms) {
  // Section 5.6.7's example, 784111777 s after 1970.
  EXPECT_EQ(http_date(784111777), "Sun, 06 Nov 1994 08:49:37 GMT");
  EXPECT_EQ(parse_http_date("Sun, 06 Nov 1994 08:49:37 GMT"), 784111777);
  EXPECT_EQ(parse_http_date("Sunday, 06-Nov-94 08:49:37 GMT"), 784111777);
  EXPECT_EQ(parse_http_date("Sun Nov  6 08:49:37 1994"), 784111777);
  EXPECT_EQ(http_date(0), "Thu, 01 Jan 1970 00:00:00 GMT");
  EXPECT_EQ(http_date(951782400), "Tue, 29 Feb 2000 00:00:00 GMT");
  for (int64_t t : {int64_t{0}, int64_t{951782399}, int64_t{1199145600}, int64_t{4102444799}})
    EXPECT_EQ(parse_http_date(http_date(t)), t) << t;
  EXPECT_EQ(parse_http_date("Tue, 29 Feb 2000 00:00:00 GMT"), 951782400);
  for (const char* bad :
       {"", "yesterday", "Wed, 30 Feb 2000 00:00:00 GMT", "Sun, 06 Nov 1994 24:00:00 GMT",
        "Sun, 06 Foo 1994 08:49:37 GMT", "Sun, 06 Nov 1994 08:49:37 UTC", "Sun, 6 Nov 1994 08:49:37 GMT"})
    EXPECT_FALSE(parse_http_date(bad)) << bad;
}

TEST(TreeHttp, Ranges) {
  ByteRange r;
  EXPECT_EQ(select_range("bytes=0-499", 10000, &r), RangeAnswer::kPart);
  EXPECT_EQ(r.first, 0u);
  EXPECT_EQ(r.last, 499u);
  EXPECT_EQ(select_range("bytes=9500-", 10000, &r), RangeAnswer::kPart);
  EXPECT_EQ(r.first, 9500u);
  EXPECT_EQ(r.last, 9999u);
  EXPECT_EQ(select_range("bytes=-500", 10000, &r), RangeAnswer::kPart);
  EXPECT_EQ(r.first, 9500u);
  EXPECT_EQ(select_range("bytes=0-99999999999999999999999", 10, &r), RangeAnswer::kPart);
  EXPECT_EQ(r.last, 9u);
  EXPECT_EQ(select_range("bytes=10-", 10, &r), RangeAnswer::kUnsatisfiable);
  EXPECT_EQ(select_range("bytes=-0", 10, &r), RangeAnswer::kUnsatisfiable);
  EXPECT_EQ(select_range("bytes=0-", 0, &r), RangeAnswer::kUnsatisfiable);
  EXPECT_EQ(select_range("bytes=-5", 0, &r), RangeAnswer::kWhole);  // satisfiable, and empty
  EXPECT_EQ(select_range("bytes=0-1,5-6", 10, &r), RangeAnswer::kWhole);
  EXPECT_EQ(select_range("bytes=20-30,40-", 10, &r), RangeAnswer::kUnsatisfiable);
  EXPECT_EQ(select_range("bytes=, 2-3 ,", 10, &r), RangeAnswer::kPart);  // empty list elements
  for (const char* ignored : {"bytes=5-2", "items=0-1", "bytes=a-", "bytes=", "bytes 0-1", "bytes=1-2-3", "bytes=--1"})
    EXPECT_EQ(select_range(ignored, 10, &r), RangeAnswer::kWhole) << ignored;
}

TEST(TreeHttp, EntityTagLists) {
  EXPECT_TRUE(etag_listed("\"a\"", "\"a\"", false));
  EXPECT_TRUE(etag_listed("\"x\", \"a\"", "\"a\"", false));
  EXPECT_TRUE(etag_listed("W/\"a\"", "\"a\"", true));
  EXPECT_FALSE(etag_listed("W/\"a\"", "\"a\"", false));  // strong comparison: weak tags never match
  EXPECT_TRUE(etag_listed("\"x,y\",\"a\"", "\"a\"", false));
  EXPECT_FALSE(etag_listed("\"x,y\"", "\"y\"", true));  // a comma inside a tag does not split it
  EXPECT_FALSE(etag_listed("a", "\"a\"", true));
  EXPECT_FALSE(etag_listed("\"a", "\"a\"", true));
}

TEST(TreeHttp, PathEncodings) {
  EXPECT_EQ(percent_decode("/a%2e%2E%2fb%00"), std::string("/a../b\0", 7));
  EXPECT_FALSE(percent_decode("%"));
  EXPECT_FALSE(percent_decode("%2"));
  EXPECT_FALSE(percent_decode("%zz"));
  EXPECT_EQ(percent_decode("%252e"), "%2e");  // once only
  EXPECT_EQ(percent_encode_path("/themis/a b\r\n\"<>%/"), "/themis/a%20b%0D%0A%22%3C%3E%25/");
  EXPECT_EQ(html_escape("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
}

}  // namespace
}  // namespace fgmcal::details
