// HttpServer's limits that a real client cannot easily reach through
// fgm-archive (issue 38): a pool's full queue answered 503 at once, and
// accept's EMFILE answered 503 through the reserved descriptor, without
// spinning; a header with CR, LF or NUL never sent; the per-peer key of an IPv6 address (its /64).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "details/http_conn.h"
#include "details/http_server.h"
#include "loopback.h"

namespace fgmcal::details {
namespace {

int connect_to(int port, int fd = -1) {
  return fgmcal::test_support::connect_loopback(port, 5, fd);
}

std::string ask(int fd, const std::string& path) {
  return fgmcal::test_support::get_until_close(fd, path);
}

double cpu_seconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) / 1e6;
}

TEST(HttpLimits, AFullQueueIsAnswered503AtOnce) {
  HttpLimits limits;
  limits.metadata_threads = 1;
  limits.max_queued = 1;
  const auto handler = [](const httplib::Request&, httplib::Response& res) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    res.set_content("ok", "text/plain");
  };
  HttpServer server(limits, handler, [](const httplib::Request&) { return false; });
  ASSERT_TRUE(server.start("127.0.0.1", 0).is_ok());
  // One running, one queued: the third is refused.
  std::vector<std::thread> first;
  std::string answers[2];
  for (int i = 0; i < 2; ++i) {
    first.emplace_back([&, i] { answers[i] = ask(connect_to(server.port()), "/"); });
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::string third = ask(connect_to(server.port()), "/");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
  EXPECT_EQ(third.rfind("HTTP/1.1 503 ", 0), 0u) << third;
  EXPECT_NE(third.find("Retry-After: 2\r\n"), std::string::npos);
  for (auto& t : first) t.join();
  for (const auto& a : answers) EXPECT_EQ(a.rfind("HTTP/1.1 200 ", 0), 0u) << a;
  EXPECT_EQ(server.counters().queue_full.load(), 1u);
  server.stop();
}

TEST(HttpLimits, ARequestWhoseClientResetWhileItWaitedIsNotRun) {
  HttpLimits limits;
  limits.metadata_threads = 1;
  std::atomic<int> slow_runs{0}, gone_runs{0};
  const auto handler = [&](const httplib::Request& req, httplib::Response& res) {
    if (req.path == "/slow") {
      ++slow_runs;
      std::this_thread::sleep_for(std::chrono::milliseconds(800));
    } else {
      ++gone_runs;
    }
    res.set_content("ok", "text/plain");
  };
  HttpServer server(limits, handler, [](const httplib::Request&) { return false; });
  ASSERT_TRUE(server.start("127.0.0.1", 0).is_ok());
  std::string slow;
  std::thread first([&] { slow = ask(connect_to(server.port()), "/slow"); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the one thread is busy
  // A request queued behind it, then the client resets (SO_LINGER 0: RST, not FIN).
  const int gone = connect_to(server.port());
  const std::string req = "GET /gone HTTP/1.1\r\nHost: x\r\n\r\n";
  ASSERT_EQ(::send(gone, req.data(), req.size(), MSG_NOSIGNAL), static_cast<ssize_t>(req.size()));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const linger now{1, 0};
  ::setsockopt(gone, SOL_SOCKET, SO_LINGER, &now, sizeof now);
  ::close(gone);
  // One that half-closed after its request is still answered (RFC 9112 9.6).
  const int half = connect_to(server.port());
  ASSERT_EQ(::send(half, req.data(), req.size(), MSG_NOSIGNAL), static_cast<ssize_t>(req.size()));
  ::shutdown(half, SHUT_WR);
  first.join();
  std::string got;
  char buf[4096];
  ssize_t n;
  while ((n = ::recv(half, buf, sizeof buf, 0)) > 0) got.append(buf, static_cast<size_t>(n));
  ::close(half);
  EXPECT_EQ(slow.rfind("HTTP/1.1 200 ", 0), 0u) << slow;
  EXPECT_EQ(got.rfind("HTTP/1.1 200 ", 0), 0u) << got;
  EXPECT_EQ(slow_runs.load(), 1);
  EXPECT_EQ(gone_runs.load(), 1);  // the half-closed one only
  EXPECT_EQ(server.counters().abandoned.load(), 1u);
  server.stop();
}

TEST(HttpLimits, OutOfDescriptorsAClientIsAnswered503AndNothingSpins) {
  HttpServer server(
      HttpLimits{}, [](const httplib::Request&, httplib::Response& res) { res.set_content("ok", "text/plain"); },
      [](const httplib::Request&) { return false; });
  ASSERT_TRUE(server.start("127.0.0.1", 0).is_ok());
  const int client = ::socket(AF_INET, SOCK_STREAM, 0);  // made before the descriptors run out
  rlimit old{};
  ::getrlimit(RLIMIT_NOFILE, &old);
  rlimit low = old;
  low.rlim_cur = 256;
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
  std::vector<int> filler;
  for (int fd; (fd = ::dup(0)) >= 0;) filler.push_back(fd);
  const int fd = connect_to(server.port(), client);
  ASSERT_GE(fd, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const double c0 = cpu_seconds();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const double used = cpu_seconds() - c0;
  std::string got;
  char buf[1024];
  ssize_t n;
  while ((n = ::recv(fd, buf, sizeof buf, 0)) > 0) got.append(buf, static_cast<size_t>(n));
  ::close(fd);
  for (int f : filler) ::close(f);
  ::setrlimit(RLIMIT_NOFILE, &old);
  EXPECT_EQ(got.rfind("HTTP/1.1 503 ", 0), 0u) << got;
  EXPECT_LT(used, 0.3) << "the I/O thread spins on EMFILE";
  // With descriptors back, clients are served again.
  const std::string again = ask(connect_to(server.port()), "/");
  EXPECT_EQ(again.rfind("HTTP/1.1 200 ", 0), 0u) << again;
  server.stop();
}

// The per-peer limit counts an IPv6 host's whole /64 as one peer (a host is
// usually given one), an IPv4 or v4-mapped address as itself.
TEST(HttpLimits, PeersAreCountedPerAddressOrPerIpv6Slash64) {
  const auto key = [](int family, const char* text) {
    sockaddr_storage sa{};
    sa.ss_family = static_cast<sa_family_t>(family);
    if (family == AF_INET6)
      ::inet_pton(AF_INET6, text, &reinterpret_cast<sockaddr_in6*>(&sa)->sin6_addr);
    else
      ::inet_pton(AF_INET, text, &reinterpret_cast<sockaddr_in*>(&sa)->sin_addr);
    int port = 0;
    std::string k;
    const std::string ip = peer_address(sa, &port, &k);
    return ip + " " + k;
  };
  EXPECT_EQ(key(AF_INET6, "2001:db8:1:2:aaaa::1"), "2001:db8:1:2:aaaa::1 2001:db8:1:2::/64");
  EXPECT_EQ(key(AF_INET6, "2001:db8:1:2:ffff:1:2:3"), "2001:db8:1:2:ffff:1:2:3 2001:db8:1:2::/64");
  EXPECT_EQ(key(AF_INET6, "2001:db8:1:3::1"), "2001:db8:1:3::1 2001:db8:1:3::/64");
  EXPECT_EQ(key(AF_INET6, "::ffff:192.0.2.7"), "::ffff:192.0.2.7 ::ffff:192.0.2.7");
  EXPECT_EQ(key(AF_INET, "192.0.2.7"), "192.0.2.7 192.0.2.7");
}

// A handler's header (or reason) holding CR, LF or NUL is never sent: the
// response becomes a 500, counted, whatever the handler meant.
TEST(HttpLimits, AHeaderWithCrLfOrNulIsA500NeverSent) {
  const auto handler = [](const httplib::Request& req, httplib::Response& res) {
    res.set_content("meant", "text/plain");
    if (req.path == "/crlf") res.headers.emplace("Location", "/x\r\nSet-Cookie: pwn=1");
    if (req.path == "/nul") res.headers.emplace("Location", std::string("/x\0\r\nSet-Cookie: pwn=1", 22));
    if (req.path == "/name") res.headers.emplace("X-A\r\nSet-Cookie", "pwn=1");
    if (req.path == "/reason") res.reason = "OK\r\nSet-Cookie: pwn=1";
  };
  HttpServer server(HttpLimits{}, handler, [](const httplib::Request&) { return false; });
  ASSERT_TRUE(server.start("127.0.0.1", 0).is_ok());
  for (const char* path : {"/crlf", "/nul", "/name", "/reason"}) {
    const std::string got = ask(connect_to(server.port()), path);
    EXPECT_EQ(got.rfind("HTTP/1.1 500 ", 0), 0u) << path << ": " << got;
    EXPECT_EQ(got.find("pwn"), std::string::npos) << path;
    EXPECT_EQ(got.find("meant"), std::string::npos) << path;
  }
  EXPECT_EQ(ask(connect_to(server.port()), "/fine").rfind("HTTP/1.1 200 ", 0), 0u);
  EXPECT_EQ(server.counters().unsafe_headers.load(), 4u);
  server.stop();
}

}  // namespace
}  // namespace fgmcal::details
