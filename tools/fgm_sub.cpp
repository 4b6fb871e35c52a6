// fgm-sub: subscribes to fgmcald and prints frames or writes them as CSV:
// SSL (topic "<probe>"), DSL/GSE/GSM ("dsl/<probe>", ...) as
// time,bx,by,bz,flags,cal_time,probe,sequence; spin fits ("fgs/<probe>") as
// time,bx,by,bz,a,sigma,npoints[,bx_gse,...][,bx_gsm,...]. Shortest
// round-trip numbers, the formats `fgmcal apply` writes.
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
#include "fgmcal/curve_client.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/spin_fit_csv.h"
#include "fgmcal/zmq_transport.h"

namespace pb = themis::fgm::v1;

namespace {

struct Args {
  std::string input = "tcp://127.0.0.1:7601", csv, probe, topic, server_key, client_key;
  size_t count = 0;
  double duration = 0, idle_exit = 0;
  bool quiet = false;
};

// One SslFrame: its rows to the CSV, a line to stdout.
void on_frame(const pb::SslFrame& f, std::FILE* out, bool print) {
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
  if (!print) return;
  const double b = n ? std::sqrt(f.bx(0) * f.bx(0) + f.by(0) * f.by(0) + f.bz(0) * f.bz(0)) : 0.0;
  std::printf("%s seq %llu t0 %.3f n %d rate %g Hz  B[0] = (%.3f, %.3f, %.3f) nT  |B| %.3f  cal v%llu flags %u\n",
              f.probe().c_str(), static_cast<unsigned long long>(f.sequence()), f.start_time(), n, f.sample_rate(),
              n ? f.bx(0) : 0.0, n ? f.by(0) : 0.0, n ? f.bz(0) : 0.0, b,
              static_cast<unsigned long long>(f.cal_version()), f.flags());
  std::fflush(stdout);
}

// One SpinFit: a row (the header with the first, its GSE/GSM columns as that fit carries them).
void on_fit(const pb::SpinFit& f, std::FILE* out, bool* header, bool print) {
  if (out) {
    const bool gse = f.gse_size() == 3, gsm = f.gsm_size() == 3;
    if (!*header) {
      std::fputs(fgmcal::spin_fit_csv_header(gse, gsm).c_str(), out);
      *header = true;
    }
    char line[fgmcal::kMaxSpinFitRowChars];
    fgmcal::SpinFitRow r{f.time(),
                         f.bx(),
                         f.by(),
                         f.bz(),
                         f.a(),
                         f.sigma(),
                         f.npoints(),
                         gse ? f.gse().data() : nullptr,
                         gsm ? f.gsm().data() : nullptr};
    std::fwrite(line, 1, static_cast<size_t>(fgmcal::write_spin_fit_row(line, r) - line), out);
  }
  if (!print) return;
  std::printf("%s spin %.3f  B_dsl = (%.3f, %.3f, %.3f) nT  a %.3f sigma %.3f npoints %u\n", f.probe().c_str(),
              f.time(), f.bx(), f.by(), f.bz(), f.a(), f.sigma(), f.npoints());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fgm-sub: receive calibrated frames (SslFrame) or spin fits (SpinFit) from fgmcald"};
  Args a;
  app.add_option("--input", a.input, "Endpoint to connect (fgmcald output)");
  app.add_option("--probe", a.probe, "Subscribe to one probe's SSL topic (default: all)");
  app.add_option("--topic", a.topic,
                 "Subscribe to this topic instead: dsl/<probe>, gse/<probe>, gsm/<probe> (frames) or fgs/<probe> "
                 "(spin fits); a prefix such as fgs/ takes every probe");
  app.add_option("--csv", a.csv, "Write every sample (or spin fit) to this CSV file ('-' = stdout)");
  app.add_option("--count", a.count, "Exit after this many messages");
  app.add_option("--duration", a.duration, "Exit after this many seconds");
  app.add_option("--idle-exit", a.idle_exit, "Exit after this many seconds without a message (once one arrived)");
  app.add_flag("--quiet", a.quiet, "No per-message lines");
  app.add_option("--server-key", a.server_key,
                 "CURVE: the daemon's public key file (PREFIX.pub from `fgmcald keygen`); with --client-key")
      ->check(CLI::ExistingFile);
  app.add_option("--client-key", a.client_key,
                 "CURVE: this client's key pair (PREFIX.key from `fgmcald keygen`, mode 0600; its public key in the "
                 "daemon's allowed_subscribers). A refused handshake is logged and retried (1 s .. 30 s)")
      ->check(CLI::ExistingFile);
  FGMCAL_CLI_PARSE(app, argc, argv);

  const bool fits = a.topic.rfind("fgs/", 0) == 0;
  zmq::context_t ctx(1);
  fgmcal::transport::SocketOptions so;
  so.subscribe = {a.topic.empty() ? a.probe : a.topic};
  so.hwm = 100000;
  if (auto st = fgmcal::transport::load_client_keys(a.server_key, a.client_key, &so); !st.is_ok()) {
    std::fprintf(stderr, "fgm-sub: error: %s\n", st.message().c_str());
    return 1;
  }
  auto sock = fgmcal::transport::ReconnectingSubscriber::open(
      ctx, a.input, so, [](const std::string& m) { std::fprintf(stderr, "fgm-sub: warning: %s\n", m.c_str()); });
  if (!sock.is_ok()) {
    std::fprintf(stderr, "fgm-sub: error: %s\n", sock.status().message().c_str());
    return 1;
  }
  std::FILE* out = nullptr;
  if (!a.csv.empty()) {
    out = a.csv == "-" ? stdout : std::fopen(a.csv.c_str(), "w");
    if (!out) {
      std::fprintf(stderr, "fgm-sub: error: %s: cannot open: %s\n", a.csv.c_str(), std::strerror(errno));
      return 1;
    }
    if (!fits) std::fputs(fgmcal::calibrated_csv_header({.frame = true, .spin_tone = false}).c_str(), out);
  }
  pb::SslFrame f;
  pb::SpinFit fit;
  zmq::message_t topic, payload;
  bool has_topic = false, header = false;
  size_t got = 0;
  const bool print = !a.quiet && a.csv != "-";
  const auto t_start = std::chrono::steady_clock::now();
  auto last = t_start;
  while (a.count == 0 || got < a.count) {
    const auto now = std::chrono::steady_clock::now();
    if (a.duration > 0 && now - t_start > std::chrono::duration<double>(a.duration)) break;
    if (a.idle_exit > 0 && got > 0 && now - last > std::chrono::duration<double>(a.idle_exit)) break;
    const auto st = sock.value()->recv(topic, payload, &has_topic, 100);
    if (st != fgmcal::transport::RecvStatus::kMessage) continue;
    const bool ok = fits ? fit.ParseFromArray(payload.data(), static_cast<int>(payload.size()))
                         : f.ParseFromArray(payload.data(), static_cast<int>(payload.size()));
    if (!ok) {
      std::fprintf(stderr, "fgm-sub: warning: a payload of %zu bytes is not a%s\n", payload.size(),
                   fits ? " SpinFit" : "n SslFrame");
      continue;
    }
    ++got;
    last = std::chrono::steady_clock::now();
    if (fits)
      on_fit(fit, out, &header, print);
    else
      on_frame(f, out, print);
  }
  if (out && out != stdout) std::fclose(out);
  std::fprintf(stderr, "fgm-sub: received %zu %s", got, fits ? "spin fits" : "frames");
  if (sock.value()->handshake_failures())
    std::fprintf(stderr, "; %llu CURVE handshakes refused, %llu reconnects",
                 static_cast<unsigned long long>(sock.value()->handshake_failures()),
                 static_cast<unsigned long long>(sock.value()->reconnects()));
  std::fputc('\n', stderr);
  return 0;
}
