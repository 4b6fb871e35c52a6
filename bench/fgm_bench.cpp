// fgm-bench: load generator and meter for a running fgmcald (or its
// --null-forwarder baseline). Publishes RawFrames to the daemon's bound input
// and subscribes to its output.
//   throughput: as fast as back-pressure allows, prints SSL samples/s out;
//   latency:    paced at --frames-per-second, prints p50/p99/p99.9 of
//               publish -> SslFrame received (same host, steady clock).
// Prints one JSON line.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "fgm.pb.h"
#include "fgmcal/exit_codes.h"

namespace pb = themis::fgm::v1;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  CLI::App app{"fgm-bench: end-to-end throughput/latency of fgmcald"};
  std::string input, output, mode = "throughput", subscribe;
  size_t samples = 1024, frames = 2000;
  double fps = 5.0, seconds = 10.0;
  int probes = 5;
  app.add_option("--input", input, "Daemon input endpoint (the daemon binds it)")->required();
  app.add_option("--output", output, "Daemon output endpoint")->required();
  app.add_option("--mode", mode, "throughput | latency")->check(CLI::IsMember({"throughput", "latency"}));
  app.add_option("--samples", samples, "Samples per frame");
  app.add_option("--frames", frames, "Frames to send (throughput)");
  app.add_option("--frames-per-second", fps, "Total frame rate (latency)");
  app.add_option("--seconds", seconds, "Duration (latency)");
  app.add_option("--probes", probes, "Probes to rotate over (1..5)")->check(CLI::Range(1, 5));
  app.add_option("--subscribe", subscribe,
                 "Topic prefix to subscribe to (default: every topic). \"th\" takes the SSL frames only: the "
                 "products are then made and published, but to no subscriber (their computation without their "
                 "transport)");
  bool perigee = false, spinning = false, sun_pulse = false;
  app.add_flag("--sun-pulse", sun_pulse,
               "Give every frame a phase reference (sun_pulse_time), so the daemon's products (DSL, GSE, GSM, "
               "spin fits) are made; their messages (topics with a '/') are received and counted apart");
  app.add_flag("--spinning", spinning,
               "A 30 nT field spinning in the spin plane (3 s) with a 2 nT offset on a continuous time axis: "
               "the live spin-tone estimate fits every chunk, every spin is fitted");
  app.add_flag("--perigee", perigee,
               "Counts of a 3500 nT field crossing the DAC threshold (default: a small field far below it)");
  FGMCAL_CLI_PARSE(app, argc, argv);
  static const char* kProbes[] = {"tha", "thb", "thc", "thd", "the"};

  zmq::context_t ctx(2);
  zmq::socket_t sub(ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, subscribe);
  sub.set(zmq::sockopt::rcvhwm, 0);
  sub.connect(output);
  zmq::socket_t pub(ctx, zmq::socket_type::pub);
  pub.set(zmq::sockopt::xpub_nodrop, 1);
  pub.set(zmq::sockopt::sndhwm, 1000);
  pub.set(zmq::sockopt::linger, 5000);
  pub.connect(input);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  const bool latency = mode == "latency";
  const size_t total = latency ? static_cast<size_t>(fps * seconds) : frames;
  std::vector<Clock::time_point> sent(total), recvd(total);
  std::vector<std::string> payloads;
  pb::RawFrame f;
  auto make = [&](size_t seq) {
    f.Clear();
    f.set_probe(kProbes[seq % static_cast<size_t>(probes)]);
    f.set_datatype(pb::FGH);
    f.set_sequence(seq);
    f.set_start_time(spinning ? 1.7e9 + static_cast<double>(seq) * static_cast<double>(samples) / 128.0
                              : 1.7e9 + static_cast<double>(seq));
    f.set_sample_rate(128.0);
    f.set_spin_period(3.0);
    if (sun_pulse) f.set_sun_pulse_time(1.7e9 - 0.5);
    for (size_t i = 0; i < samples; ++i) {
      if (spinning) {
        const double t = (static_cast<double>(seq) * static_cast<double>(samples) + static_cast<double>(i)) / 128.0;
        const double kr = 25000.0 / 8388608.0, ph = 2 * 3.14159265358979 * t / 3.0;
        f.add_b1(static_cast<int32_t>((30.0 * std::cos(ph) + 2.0) / kr));
        f.add_b2(static_cast<int32_t>((30.0 * std::sin(ph) - 1.0) / kr));
        f.add_b3(static_cast<int32_t>(10.0 / kr));
        continue;
      }
      if (perigee) {
        // A ~3500 nT field spinning through the DAC threshold (132000 counts) twice a spin,
        // with the hardware's 1600-count jump above it: the DAC correction's worst case.
        const double t = (static_cast<double>(seq) * static_cast<double>(samples) + static_cast<double>(i)) / 128.0;
        for (int c = 0; c < 3; ++c) {
          const double v = 1.17e6 * std::sin(2 * 3.14159265358979 * t / 3.0 + c);
          const auto b = static_cast<int32_t>(v + (v >= 132000 ? 1600 : 0));
          if (c == 0) f.add_b1(b);
          if (c == 1) f.add_b2(b);
          if (c == 2) f.add_b3(b);
        }
        continue;
      }
      f.add_b1(static_cast<int32_t>(i * 7 + seq));
      f.add_b2(-static_cast<int32_t>(i * 3));
      f.add_b3(static_cast<int32_t>(i + 1000));
    }
    return f.SerializeAsString();
  };
  // Spinning: the time axis stays continuous (the spin fits, the live spin-tone estimate and the
  // GSE/GSM pieces see every frame's own time), so each frame sent is a pre-serialised one of the
  // same spin phase with its start_time rewritten in place: 192 of them (192 frames are a whole
  // number of 3 s spins at 128, 1024 and 4096 samples) and where each one's start_time lies.
  const size_t templates = spinning ? 192 : 64;
  std::vector<size_t> time_at;
  if (!latency) {  // pre-serialise so the sender measures the daemon, not protobuf here
    for (size_t i = 0; i < std::min<size_t>(total, templates); ++i) {
      payloads.push_back(make(i));
      if (!spinning) continue;
      char field[9] = {0x21};  // start_time: field 4, a fixed64
      const double t = f.start_time();
      std::memcpy(field + 1, &t, 8);
      const size_t at = payloads.back().find(std::string_view(field, 9));
      if (at == std::string::npos) return 2;
      time_at.push_back(at + 1);
    }
  }
  std::atomic<size_t> received{0};
  std::atomic<uint64_t> samples_out{0}, product_messages{0};
  std::thread rx([&] {
    zmq::message_t topic, msg;
    pb::SslFrame out;
    const auto deadline = Clock::now() + std::chrono::seconds(static_cast<long>(seconds) + 120);
    while (received.load() < total && Clock::now() < deadline) {
      zmq::pollitem_t it{sub.handle(), 0, ZMQ_POLLIN, 0};
      if (zmq::poll(&it, 1, std::chrono::milliseconds(100)) == 0) continue;
      if (!sub.recv(topic) || !sub.recv(msg)) continue;
      if (std::memchr(topic.data(), '/', topic.size())) {  // a product (dsl/, gse/, gsm/, fgs/): drained, counted
        product_messages.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      const auto now = Clock::now();
      if (latency) {
        out.ParseFromArray(msg.data(), static_cast<int>(msg.size()));
        if (out.sequence() < total) recvd[out.sequence()] = now;
        samples_out += static_cast<uint64_t>(out.bx_size());
      } else {
        samples_out += samples;
        recvd[received.load()] = now;
      }
      received.fetch_add(1);
    }
  });
  const auto t0 = Clock::now();
  for (size_t i = 0; i < total; ++i) {
    if (latency) {
      const std::string p = make(i);
      std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(static_cast<double>(i) / fps)));
      sent[i] = Clock::now();
      while (!pub.send(zmq::buffer(kProbes[i % static_cast<size_t>(probes)], 3),
                       zmq::send_flags::sndmore | zmq::send_flags::dontwait))
        std::this_thread::yield();
      pub.send(zmq::buffer(p), zmq::send_flags::none);
    } else {
      std::string& p = payloads[i % payloads.size()];
      if (spinning) {  // the time make(i) gives (zmq copies the payload at send)
        const double t = 1.7e9 + static_cast<double>(i) * static_cast<double>(samples) / 128.0;
        std::memcpy(p.data() + time_at[i % payloads.size()], &t, 8);
      }
      sent[i] = Clock::now();
      while (!pub.send(zmq::buffer(kProbes[i % static_cast<size_t>(probes)], 3),
                       zmq::send_flags::sndmore | zmq::send_flags::dontwait))
        std::this_thread::yield();
      pub.send(zmq::buffer(p), zmq::send_flags::none);
    }
  }
  rx.join();
  const size_t got = received.load();
  if (latency) {
    std::vector<double> us;
    for (size_t i = 0; i < total; ++i) {
      if (recvd[i] > sent[i]) us.push_back(std::chrono::duration<double, std::micro>(recvd[i] - sent[i]).count());
    }
    std::sort(us.begin(), us.end());
    auto pct = [&](double q) {
      return us.empty() ? 0.0 : us[std::min(us.size() - 1, static_cast<size_t>(q * us.size()))];
    };
    std::printf(
        "{\"mode\":\"latency\",\"frames\":%zu,\"received\":%zu,\"fps\":%g,\"samples\":%zu,"
        "\"p50_us\":%.1f,\"p99_us\":%.1f,\"p999_us\":%.1f,\"max_us\":%.1f}\n",
        total, us.size(), fps, samples, pct(0.5), pct(0.99), pct(0.999), us.empty() ? 0.0 : us.back());
  } else {
    const double secs = got ? std::chrono::duration<double>(recvd[got - 1] - t0).count() : 0.0;
    std::printf(
        "{\"mode\":\"throughput\",\"frames\":%zu,\"received\":%zu,\"samples\":%zu,\"seconds\":%.4f,"
        "\"samples_per_s\":%.0f,\"frames_per_s\":%.0f,\"product_messages\":%llu}\n",
        total, got, samples, secs, secs > 0 ? static_cast<double>(samples_out.load()) / secs : 0.0,
        secs > 0 ? static_cast<double>(got) / secs : 0.0, static_cast<unsigned long long>(product_messages.load()));
  }
  return got == total ? 0 : 1;
}
