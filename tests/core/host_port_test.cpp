#include "fgmcal/host_port.h"

#include <gtest/gtest.h>

namespace fgmcal {
namespace {

TEST(HostPort, SplitsAtTheLastColonAndChecksThePort) {
  std::string h;
  int p = -1;
  EXPECT_TRUE(parse_host_port("127.0.0.1:9464", &h, &p));
  EXPECT_EQ(h, "127.0.0.1");
  EXPECT_EQ(p, 9464);
  EXPECT_TRUE(parse_host_port("[::1]:0", &h, &p));
  EXPECT_EQ(h, "::1");
  EXPECT_EQ(p, 0);
  for (const char* bad : {"localhost", ":80", "host:", "host:65536", "host:-1", "host:80x", "host:8 0"}) {
    h = "keep";
    EXPECT_FALSE(parse_host_port(bad, &h, &p)) << bad;
    EXPECT_EQ(h, "keep") << bad;
  }
}

}  // namespace
}  // namespace fgmcal
