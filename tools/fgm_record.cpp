// fgm-record: captures a frame stream (raw from a feed, or SSL/DSL from
// fgmcald) into a recording (include/fgmcal/recording.h) until stopped.
// Every frame is written with one write(2) as it arrives, so a clean stop
// loses nothing and even kill -9 leaves a file readable up to its last frame.
#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <zmq.hpp>

#include "fgmcal/curve_client.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/recording.h"
#include "fgmcal/zmq_transport.h"

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop.store(true);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fgm-record: record a RawFrame or SslFrame stream to a file"};
  std::string input, out, kind = "raw", server_key, client_key;
  std::vector<std::string> probes;
  bool bind = false, append = false;
  size_t count = 0;
  double duration = 0;
  app.add_option("--input", input, "Endpoint to subscribe to")->required();
  app.add_flag("--bind", bind, "Bind instead of connect");
  app.add_option("--out", out, "Recording file")->required();
  app.add_option("--kind", kind, "raw (RawFrame feed) or ssl (fgmcald output)")->check(CLI::IsMember({"raw", "ssl"}));
  app.add_option("--probe", probes, "Topic(s) to record, e.g. tha or dsl/tha (default: all)");
  app.add_flag("--append", append, "Append to an existing recording of the same kind");
  app.add_option("--count", count, "Stop after this many frames");
  app.add_option("--duration", duration, "Stop after this many seconds");
  app.add_option("--server-key", server_key, "CURVE: the daemon's public key file (PREFIX.pub); with --client-key")
      ->check(CLI::ExistingFile);
  app.add_option("--client-key", client_key,
                 "CURVE: this client's key pair (PREFIX.key, mode 0600); a refused handshake is logged and retried")
      ->check(CLI::ExistingFile);
  FGMCAL_CLI_PARSE(app, argc, argv);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  auto w = fgmcal::RecordingWriter::create(
      out, kind == "raw" ? fgmcal::RecordingKind::kRaw : fgmcal::RecordingKind::kSsl, append);
  if (!w.is_ok()) {
    std::fprintf(stderr, "fgm-record: error: %s\n", w.status().message().c_str());
    return 1;
  }
  zmq::context_t ctx(1);
  fgmcal::transport::SocketOptions so;
  so.bind = bind;
  so.hwm = 100000;
  if (!probes.empty()) so.subscribe = probes;
  if (auto st = fgmcal::transport::load_client_keys(server_key, client_key, &so); !st.is_ok()) {
    std::fprintf(stderr, "fgm-record: error: %s\n", st.message().c_str());
    return 1;
  }
  auto sock = fgmcal::transport::ReconnectingSubscriber::open(
      ctx, input, so, [](const std::string& m) { std::fprintf(stderr, "fgm-record: warning: %s\n", m.c_str()); });
  if (!sock.is_ok()) {
    std::fprintf(stderr, "fgm-record: error: %s\n", sock.status().message().c_str());
    return 1;
  }
  zmq::message_t topic, payload;
  bool has_topic = false;
  auto record = [&]() {
    const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    const std::string_view t = has_topic ? std::string_view(topic.data<char>(), topic.size()) : std::string_view();
    return w.value().append(now, t, payload.data(), payload.size());
  };
  auto room = [&] { return count == 0 || w.value().records() < count; };
  const auto t0 = std::chrono::steady_clock::now();
  while (!g_stop.load() && room()) {
    if (duration > 0 && std::chrono::steady_clock::now() - t0 > std::chrono::duration<double>(duration)) break;
    if (sock.value()->recv(topic, payload, &has_topic, 100) != fgmcal::transport::RecvStatus::kMessage) {
      continue;
    }
    if (const fgmcal::Status s = record(); !s.is_ok()) {
      std::fprintf(stderr, "fgm-record: error: %s\n", s.message().c_str());
      return 1;
    }
  }
  // Drain what is already queued, then make it durable.
  while (room() && sock.value()->recv(topic, payload, &has_topic, 0) == fgmcal::transport::RecvStatus::kMessage) {
    if (!record().is_ok()) break;
  }
  (void)w.value().sync();
  std::fprintf(stderr, "fgm-record: %llu frames written to %s\n", static_cast<unsigned long long>(w.value().records()),
               out.c_str());
  return 0;
}
