// fgm-sub: subscribes to fgmcald and prints SSL vectors or writes them as CSV
// (time,bx,by,bz,flags,cal_time,probe,sequence; shortest round-trip numbers).
#include <CLI/CLI.hpp>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <zmq.hpp>

#include "fgm.pb.h"
#include "fgmcal/calibrated_csv.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/zmq_transport.h"

namespace pb = themis::fgm::v1;

int main(int argc, char** argv) {
  CLI::App app{"fgm-sub: receive calibrated SSL frames (SslFrame) from fgmcald"};
  std::string input = "tcp://127.0.0.1:7601", csv, probe;
  size_t count = 0;
  double duration = 0, idle_exit = 0;
  bool quiet = false;
  app.add_option("--input", input, "Endpoint to connect (fgmcald output)");
  app.add_option("--probe", probe, "Subscribe to one probe's topic (default: all)");
  app.add_option("--csv", csv, "Write every sample to this CSV file ('-' = stdout)");
  app.add_option("--count", count, "Exit after this many frames");
  app.add_option("--duration", duration, "Exit after this many seconds");
  app.add_option("--idle-exit", idle_exit, "Exit after this many seconds without a frame (once one arrived)");
  app.add_flag("--quiet", quiet, "No per-frame lines");
  FGMCAL_CLI_PARSE(app, argc, argv);

  zmq::context_t ctx(1);
  fgmcal::transport::SocketOptions so;
  so.subscribe = {probe};
  so.hwm = 100000;
  auto sock = fgmcal::transport::make_socket(ctx, zmq::socket_type::sub, input, so);
  if (!sock.is_ok()) {
    std::fprintf(stderr, "fgm-sub: error: %s\n", sock.status().message().c_str());
    return 1;
  }
  std::FILE* out = nullptr;
  if (!csv.empty()) {
    out = csv == "-" ? stdout : std::fopen(csv.c_str(), "w");
    if (!out) {
      std::fprintf(stderr, "fgm-sub: error: %s: cannot open: %s\n", csv.c_str(), std::strerror(errno));
      return 1;
    }
    std::fputs(fgmcal::calibrated_csv_header({.frame = true, .spin_tone = false}).data(), out);
  }
  pb::SslFrame f;
  zmq::message_t topic, payload;
  bool has_topic = false;
  size_t frames = 0;
  const auto t_start = std::chrono::steady_clock::now();
  auto last = t_start;
  while (count == 0 || frames < count) {
    const auto now = std::chrono::steady_clock::now();
    if (duration > 0 && now - t_start > std::chrono::duration<double>(duration)) break;
    if (idle_exit > 0 && frames > 0 && now - last > std::chrono::duration<double>(idle_exit)) break;
    const auto st = fgmcal::transport::recv_frame(sock.value(), topic, payload, &has_topic, 100);
    if (st != fgmcal::transport::RecvStatus::kMessage) continue;
    if (!f.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
      std::fprintf(stderr, "fgm-sub: warning: a payload of %zu bytes is not an SslFrame\n", payload.size());
      continue;
    }
    ++frames;
    last = std::chrono::steady_clock::now();
    const int n = f.bx_size();
    if (out) {
      char line[fgmcal::kMaxCalibratedRowChars];
      fgmcal::CalibratedRow row;
      row.flags = f.flags();
      row.cal_time = f.cal_time();
      row.probe = std::string_view(f.probe()).substr(0, 16);
      row.sequence = f.sequence();
      for (int i = 0; i < n; ++i) {
        row.t = f.start_time() + static_cast<double>(i) / f.sample_rate();
        row.x = f.bx(i);
        row.y = f.by(i);
        row.z = f.bz(i);
        const char* end = fgmcal::write_calibrated_row(line, row, {.frame = true, .spin_tone = false});
        std::fwrite(line, 1, static_cast<size_t>(end - line), out);
      }
    }
    if (!quiet && csv != "-") {
      const double b = n ? std::sqrt(f.bx(0) * f.bx(0) + f.by(0) * f.by(0) + f.bz(0) * f.bz(0)) : 0.0;
      std::printf("%s seq %llu t0 %.3f n %d rate %g Hz  B[0] = (%.3f, %.3f, %.3f) nT  |B| %.3f  cal v%llu flags %u\n",
                  f.probe().c_str(), static_cast<unsigned long long>(f.sequence()), f.start_time(), n, f.sample_rate(),
                  n ? f.bx(0) : 0.0, n ? f.by(0) : 0.0, n ? f.bz(0) : 0.0, b,
                  static_cast<unsigned long long>(f.cal_version()), f.flags());
      std::fflush(stdout);
    }
  }
  if (out && out != stdout) std::fclose(out);
  std::fprintf(stderr, "fgm-sub: received %zu frames\n", frames);
  return 0;
}
