// The transport layer with real ZeroMQ sockets (inproc and ipc:// in a temp
// directory): endpoint validation, two-part send/receive, allow-list files,
// and the ZAP handler counting refusals through the atomics it is given.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "fgmcal/curve_auth.h"
#include "fgmcal/zmq_transport.h"

namespace fgmcal {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path;
  TempDir() {
    char tmpl[] = "/tmp/fgmcal_transport_XXXXXX";
    path = ::mkdtemp(tmpl);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string file(const std::string& name, const std::string& text) const {
    const fs::path p = path / name;
    std::ofstream(p) << text;
    return p.string();
  }
};

TEST(Transport, EndpointsAreTcpIpcOrInprocWithSomethingAfterTheScheme) {
  EXPECT_TRUE(transport::valid_endpoint("tcp://127.0.0.1:7600"));
  EXPECT_TRUE(transport::valid_endpoint("ipc:///tmp/x"));
  EXPECT_TRUE(transport::valid_endpoint("inproc://a"));
  EXPECT_FALSE(transport::valid_endpoint("tcp://"));
  EXPECT_FALSE(transport::valid_endpoint("http://127.0.0.1:80"));
  EXPECT_FALSE(transport::valid_endpoint("127.0.0.1:7600"));
  zmq::context_t ctx;
  auto s = transport::make_socket(ctx, zmq::socket_type::pub, "udp://127.0.0.1:1", {});
  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.status().message().find("'udp://127.0.0.1:1'"), std::string::npos) << s.status().message();
}

TEST(Transport, TwoPartFramesArriveWithTheirTopicOverIpc) {
  TempDir d;
  const std::string ep = "ipc://" + (d.path / "s").string();
  zmq::context_t ctx;
  transport::SocketOptions bind;
  bind.bind = true;
  auto pub = transport::make_socket(ctx, zmq::socket_type::pub, ep, bind);
  ASSERT_TRUE(pub.is_ok()) << pub.status().message();
  transport::SocketOptions conn;
  conn.subscribe = {"tha"};
  auto sub = transport::make_socket(ctx, zmq::socket_type::sub, ep, conn);
  ASSERT_TRUE(sub.is_ok()) << sub.status().message();
  zmq::message_t topic, payload;
  bool has_topic = false;
  transport::RecvStatus got = transport::RecvStatus::kTimeout;
  for (int i = 0; i < 200 && got != transport::RecvStatus::kMessage; ++i) {  // until the subscription is in
    ASSERT_EQ(transport::send_two_part(pub.value(), "thb", "no", 2), transport::SendStatus::kSent);
    ASSERT_EQ(transport::send_two_part(pub.value(), "tha", "frame", 5), transport::SendStatus::kSent);
    got = transport::recv_frame(sub.value(), topic, payload, &has_topic, 10);
  }
  ASSERT_EQ(got, transport::RecvStatus::kMessage);
  EXPECT_TRUE(has_topic);
  EXPECT_EQ(topic.to_string(), "tha");
  EXPECT_EQ(payload.to_string(), "frame");
}

// After stop_monitor, events of the monitored socket go nowhere and the
// context's I/O thread runs on: connections still come and go, and another
// socket pair of the same context still delivers. (Closing the monitor's
// reader while the monitor ran left libzmq's I/O thread blocked on the next
// event, which froze every socket of the context.)
TEST(Transport, StoppingAMonitorBeforeItsReaderLeavesTheContextRunning) {
  TempDir d;
  zmq::context_t ctx;
  transport::SocketOptions bind;
  bind.bind = true;
  const std::string watched_ep = "ipc://" + (d.path / "watched").string();
  auto watched = transport::make_socket(ctx, zmq::socket_type::pub, watched_ep, bind);
  ASSERT_TRUE(watched.is_ok());
  zmq::socket_t monitor = transport::monitor_socket(ctx, watched.value(), "inproc://test.monitor",
                                                    ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED);
  ASSERT_TRUE(monitor);
  transport::stop_monitor(watched.value(), monitor);
  for (int i = 0; i < 20; ++i) {  // events the stopped monitor must not try to deliver
    zmq::socket_t c(ctx, zmq::socket_type::sub);
    c.set(zmq::sockopt::linger, 0);
    c.connect(watched_ep);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const std::string ep = "ipc://" + (d.path / "other").string();
  auto pub = transport::make_socket(ctx, zmq::socket_type::pub, ep, bind);
  auto sub = transport::make_socket(ctx, zmq::socket_type::sub, ep, {});
  ASSERT_TRUE(pub.is_ok() && sub.is_ok());
  zmq::message_t topic, payload;
  bool has_topic = false;
  bool got = false;
  for (int i = 0; i < 100 && !got; ++i) {
    transport::send_two_part(pub.value(), "t", "x", 1);
    got = transport::recv_frame(sub.value(), topic, payload, &has_topic, 20) == transport::RecvStatus::kMessage;
  }
  EXPECT_TRUE(got) << "the context stopped delivering after the monitor was stopped";
}

TEST(CurveAuth, AnAllowListNamesEachBadLineAndKeepsTheGoodOnes) {
  TempDir d;
  const auto k = generate_curve_keypair();
  ASSERT_TRUE(k.is_ok());
  const std::string path = d.file("allowed", "# subscribers\n" + k.value().public_key + "\nnot-a-key\n\n");
  const auto l = read_key_list(path);
  ASSERT_TRUE(l.is_ok());
  EXPECT_EQ(l.value().keys.size(), 1u);
  EXPECT_EQ(l.value().keys.count(k.value().public_key), 1u);
  ASSERT_EQ(l.value().errors.size(), 1u);
  EXPECT_EQ(l.value().errors[0], path + ":3: not a 40-character Z85 public key");
  const auto strict = load_allowed_keys(path);
  ASSERT_FALSE(strict.is_ok());
  EXPECT_NE(strict.status().message().find(path + ":3:"), std::string::npos);
  EXPECT_FALSE(read_key_list(d.file("x", "") + ".missing").is_ok());
}

TEST(CurveAuth, TheZapHandlerRefusesAnUnknownKeyAndCountsItWhereItIsTold) {
  TempDir d;
  const auto server = generate_curve_keypair(), known = generate_curve_keypair(), stranger = generate_curve_keypair();
  ASSERT_TRUE(server.is_ok() && known.is_ok() && stranger.is_ok());
  const std::string list = d.file("allowed", known.value().public_key + "\n");
  zmq::context_t ctx;
  std::atomic<uint64_t> denied{0}, list_errors{0};
  ZapHandler zap(ctx, {{"test-domain", list}}, ZapHandler::Counters{denied, list_errors}, nullptr);
  ASSERT_TRUE(zap.start().is_ok());

  const std::string ep = "ipc://" + (d.path / "curve").string();
  transport::SocketOptions srv;
  srv.bind = true;
  srv.curve_secret = server.value().secret_key;
  srv.zap_domain = "test-domain";
  auto pub = transport::make_socket(ctx, zmq::socket_type::pub, ep, srv);
  ASSERT_TRUE(pub.is_ok()) << pub.status().message();
  auto client = [&](const CurveKeyPair& k) {
    transport::SocketOptions o;
    o.curve_public = k.public_key;
    o.curve_secret = k.secret_key;
    o.curve_server_key = server.value().public_key;
    return transport::make_socket(ctx, zmq::socket_type::sub, ep, o);
  };
  auto good = client(known.value());
  auto bad = client(stranger.value());
  ASSERT_TRUE(good.is_ok() && bad.is_ok());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  bool good_got = false;
  zmq::message_t topic, payload;
  bool has_topic = false;
  while (std::chrono::steady_clock::now() < deadline && (!good_got || denied.load() == 0)) {
    transport::send_two_part(pub.value(), "t", "x", 1);
    good_got = good_got ||
               transport::recv_frame(good.value(), topic, payload, &has_topic, 10) == transport::RecvStatus::kMessage;
  }
  EXPECT_TRUE(good_got) << "the listed key was not served";
  EXPECT_GE(denied.load(), 1u) << "the unknown key was not counted as refused";
  EXPECT_NE(transport::recv_frame(bad.value(), topic, payload, &has_topic, 50), transport::RecvStatus::kMessage);
  EXPECT_EQ(list_errors.load(), 0u);
  zap.stop();
}

}  // namespace
}  // namespace fgmcal
