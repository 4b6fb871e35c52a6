// fgm-replay: publishes a recording with its original pacing, scaled, or as
// fast as the receiver takes it. At --speed max nothing is lost: it waits for
// subscribers and uses a NODROP publisher, so a slow receiver pushes back.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <thread>
#include <zmq.hpp>

#include "fgm.pb.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/iso_time.h"
#include "fgmcal/recording.h"
#include "fgmcal/zmq_transport.h"

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop.store(true);
}

// Data time and probe of a payload (RawFrame or SslFrame share field numbers 1 and 4).
bool frame_info(fgmcal::RecordingKind kind, const std::string& payload, std::string* probe, double* t) {
  if (kind == fgmcal::RecordingKind::kRaw) {
    themis::fgm::v1::RawFrame f;
    if (!f.ParseFromString(payload)) return false;
    *probe = f.probe();
    *t = f.start_time();
  } else {
    themis::fgm::v1::SslFrame f;
    if (!f.ParseFromString(payload)) return false;
    *probe = f.probe();
    *t = f.start_time();
  }
  return true;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fgm-replay: publish a recording (RawFrame or SslFrame stream)"};
  std::string file, output = "tcp://127.0.0.1:7600", speed = "realtime", from, to;
  std::vector<std::string> probes;
  bool loop = false, connect = false;
  double wait_s = 10;
  unsigned subscribers = 1;
  app.add_option("file", file, "Recording")->required()->check(CLI::ExistingFile);
  app.add_option("--output", output,
                 "Endpoint (binds; --connect to connect to a bound input such as fgmcald --input-bind)");
  app.add_flag("--connect", connect, "Connect instead of bind");
  app.add_option("--speed", speed, "realtime | <factor> | max");
  app.add_option("--from", from, "Skip frames whose data time is before this ISO time");
  app.add_option("--to", to, "Stop at frames whose data time is after this ISO time");
  app.add_option("--probe", probes, "Only these probes");
  app.add_flag("--loop", loop, "Start again at the end");
  app.add_option("--wait-subscribers", wait_s, "Seconds to wait for subscribers (bind mode)");
  app.add_option("--subscribers", subscribers, "Subscriptions to wait for (bind mode)");
  FGMCAL_CLI_PARSE(app, argc, argv);

  double factor = 1.0;
  const bool max = speed == "max";
  if (!max && speed != "realtime") {
    char* end = nullptr;
    factor = std::strtod(speed.c_str(), &end);
    if (!end || *end != '\0' || !(factor > 0) || !std::isfinite(factor)) {
      std::fprintf(stderr, "fgm-replay: error: --speed '%s' is not realtime, a factor > 0 or max\n", speed.c_str());
      return 2;
    }
  }
  double t_from = -INFINITY, t_to = INFINITY;
  if (!from.empty()) {
    auto t = fgmcal::parse_iso_time(from);
    if (!t) return std::fprintf(stderr, "fgm-replay: error: --from '%s' is not an ISO time\n", from.c_str()), 2;
    t_from = *t;
  }
  if (!to.empty()) {
    auto t = fgmcal::parse_iso_time(to);
    if (!t) return std::fprintf(stderr, "fgm-replay: error: --to '%s' is not an ISO time\n", to.c_str()), 2;
    t_to = *t;
  }
  const std::set<std::string> want(probes.begin(), probes.end());
  auto reader = fgmcal::RecordingReader::open(file);
  if (!reader.is_ok()) return std::fprintf(stderr, "fgm-replay: error: %s\n", reader.status().message().c_str()), 1;
  // Count frames up front for the progress display / ETA.
  uint64_t total = 0;
  {
    fgmcal::RecordingFrame f;
    while (reader.value().next(&f)) ++total;
    if (reader.value().torn_tail()) std::fprintf(stderr, "fgm-replay: %s\n", reader.value().tail_message().c_str());
    reader.value().rewind();
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  zmq::context_t ctx(1);
  fgmcal::transport::SocketOptions so;
  so.bind = !connect;
  so.nodrop = true;
  so.linger_ms = 30000;
  so.xpub_verbose = true;  // count every subscriber, not one per topic
  auto sock = fgmcal::transport::make_socket(ctx, connect ? zmq::socket_type::pub : zmq::socket_type::xpub, output, so);
  if (!sock.is_ok()) return std::fprintf(stderr, "fgm-replay: error: %s\n", sock.status().message().c_str()), 1;
  zmq::socket_t& s = sock.value();
  if (!connect) {
    const unsigned subs = fgmcal::transport::wait_for_subscribers(s, subscribers, wait_s, &g_stop);
    if (subs < subscribers) {
      std::fprintf(stderr, "fgm-replay: error: only %u of %u subscribers after %.1f s\n", subs, subscribers, wait_s);
      return 1;
    }
  } else {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let the connection and subscription settle
  }
  const bool tty = isatty(STDERR_FILENO) != 0;
  uint64_t sent = 0, seen = 0;
  const auto wall0 = std::chrono::steady_clock::now();
  auto last_print = wall0;
  double data_t = 0;
  fgmcal::RecordingFrame f;
  std::string probe;
  do {
    reader.value().rewind();
    bool first = true;
    double rec0 = 0;
    const auto pass0 = std::chrono::steady_clock::now();
    while (!g_stop.load() && reader.value().next(&f)) {
      ++seen;
      double t = 0;
      if (!frame_info(reader.value().kind(), f.payload, &probe, &t)) continue;
      if (!want.empty() && !want.count(probe)) continue;
      if (t < t_from) continue;
      if (t > t_to) break;
      if (first) {
        rec0 = f.recv_time;
        first = false;
      }
      if (!max) {
        const double due = (f.recv_time - rec0) / factor;
        std::this_thread::sleep_until(pass0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                  std::chrono::duration<double>(due)));
      }
      const std::string_view topic = f.topic.empty() ? std::string_view(probe) : std::string_view(f.topic);
      while (fgmcal::transport::send_two_part(s, topic, f.payload.data(), f.payload.size()) ==
                 fgmcal::transport::SendStatus::kWouldBlock &&
             !g_stop.load()) {
        std::this_thread::sleep_for(std::chrono::microseconds(50));
      }
      ++sent;
      data_t = t;
      const auto now = std::chrono::steady_clock::now();
      if (tty && now - last_print > std::chrono::milliseconds(250)) {
        last_print = now;
        const double el = std::chrono::duration<double>(now - wall0).count();
        const double rate = el > 0 ? static_cast<double>(sent) / el : 0;
        const uint64_t pos = total ? seen % total : 0;
        const double left = rate > 0 ? static_cast<double>(total - pos) / rate : 0.0;
        std::fprintf(stderr, "\rfgm-replay: %llu/%llu frames, data time %s, %.0f frames/s, ETA %.0f s   ",
                     static_cast<unsigned long long>(sent), static_cast<unsigned long long>(total),
                     fgmcal::format_iso_time(data_t).c_str(), rate, left);
      }
    }
  } while (loop && !g_stop.load());
  // At the end of a recording the 30 s linger lets subscribers take the last
  // frames; stopped by a signal (the only way out of --loop), the operator
  // wants the tool gone, not a queue flushed to subscribers that may be gone too.
  if (g_stop.load()) {
    try {
      s.set(zmq::sockopt::linger, 1000);
    } catch (const zmq::error_t&) {
    }
  }
  if (tty) std::fputc('\n', stderr);
  std::fprintf(stderr, "fgm-replay: %llu frames published from %s\n", static_cast<unsigned long long>(sent),
               file.c_str());
  return 0;
}
