// HttpServer's sized bodies (set_content_provider with a length) on a real
// loopback socket, read by a bare client: the announced length, the body as
// written, and a body that stops short or runs over ending the connection;
// readers taking nothing of an in-memory response holding no worker.
#include "details/http_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <vector>

#include "loopback.h"

namespace fgmcal::details {
namespace {

// What the server sent for `path` until it closed the connection (or 10 s).
std::string fetch_until_close(int port, const std::string& path) {
  const int fd = fgmcal::test_support::connect_loopback(port, 10);
  if (fd < 0) return "connect failed";
  return fgmcal::test_support::get_until_close(fd, path);
}

std::string body_of(const std::string& response) {
  const size_t end = response.find("\r\n\r\n");
  return end == std::string::npos ? std::string() : response.substr(end + 4);
}

class SizedBodyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto handler = [](const httplib::Request& req, httplib::Response& res) {
      // Each provider writes `written` bytes of a body announced as 100000.
      const size_t written = req.path == "/whole" ? 100000 : req.path == "/short" ? 40000 : 100001;
      res.set_content_provider(100000, "application/octet-stream", [written](size_t, size_t, httplib::DataSink& sink) {
        std::string piece(1000, 'x');
        for (size_t at = 0; at < written; at += piece.size()) {
          piece.assign(std::min<size_t>(1000, written - at), static_cast<char>('a' + at / 1000 % 26));
          if (!sink.write(piece.data(), piece.size())) return true;
        }
        if (written == 100000) sink.done();
        return true;
      });
    };
    server_ = std::make_unique<HttpServer>(HttpLimits{}, handler, [](const httplib::Request&) { return true; });
    ASSERT_TRUE(server_->start("127.0.0.1", 0).is_ok());
  }
  void TearDown() override { server_->stop(); }
  std::unique_ptr<HttpServer> server_;
};

TEST_F(SizedBodyTest, AnnouncesItsLengthAndSendsTheBodyAsWritten) {
  const std::string r = fetch_until_close(server_->port(), "/whole");
  EXPECT_NE(r.find("Content-Length: 100000\r\n"), std::string::npos) << r.substr(0, 300);
  EXPECT_EQ(r.find("Transfer-Encoding"), std::string::npos);
  const std::string body = body_of(r);
  ASSERT_EQ(body.size(), 100000u);
  for (size_t at = 0; at < body.size(); at += 1000) ASSERT_EQ(body[at], static_cast<char>('a' + at / 1000 % 26)) << at;
}

TEST_F(SizedBodyTest, ABodyThatStopsShortEndsTheConnectionShortOfItsLength) {
  const std::string r = fetch_until_close(server_->port(), "/short");
  EXPECT_NE(r.find("Content-Length: 100000\r\n"), std::string::npos);
  EXPECT_EQ(body_of(r).size(), 40000u);  // then the server closed: the client knows it is incomplete
}

TEST_F(SizedBodyTest, ABodyThatWouldRunOverIsCutAtItsLengthAndEndsTheConnection) {
  const std::string r = fetch_until_close(server_->port(), "/over");
  EXPECT_NE(r.find("Content-Length: 100000\r\n"), std::string::npos);
  EXPECT_EQ(body_of(r).size(), 100000u);  // never a byte past the length (the next response's place)
}

// Issue 38: readers that take nothing of a large in-memory response hold
// no worker (the I/O thread finishes it), so with every metadata thread's
// worth of them open, another request is still answered at once. With the
// writes in the workers, each held its thread for the write timeout.
TEST(SlowReaders, InMemoryResponsesHoldNoWorker) {
  HttpLimits limits;
  limits.metadata_threads = 2;
  const auto handler = [](const httplib::Request& req, httplib::Response& res) {
    if (req.path == "/big")
      res.set_content(std::string(16 << 20, 'x'), "application/octet-stream");
    else
      res.set_content("ok", "text/plain");
  };
  HttpServer server(limits, handler, [](const httplib::Request&) { return false; });
  ASSERT_TRUE(server.start("127.0.0.1", 0).is_ok());
  std::vector<int> stalled;
  for (int i = 0; i < 4; ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    const int small = 4096;
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(server.port()));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    const std::string req = "GET /big HTTP/1.1\r\nHost: x\r\n\r\n";
    (void)::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
    stalled.push_back(fd);
  }
  ::usleep(300000);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string r = fetch_until_close(server.port(), "/small");
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(body_of(r), "ok") << r.substr(0, 200);
  EXPECT_LT(took, 1.0);
  for (int fd : stalled) ::close(fd);
  server.stop();
}

}  // namespace
}  // namespace fgmcal::details
