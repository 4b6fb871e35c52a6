// fgm-sim: publishes realistic raw FGM frames. A constant field B_dsl on a
// probe spinning with period T is seen in SSL as Rz(-2 pi (t - t_sun)/T) B_dsl;
// samples tagged with the averaging filter mode are first averaged over their
// window [t, t + 1/f_s] as the on-board filter does; counts come from the
// inverse chain (Mcal kr)^-1 (B + Ocal) of the probe's cal file, rounded.
// The socket is an XPUB that waits for subscribers and never drops (NODROP):
// a slow receiver back-pressures the simulator instead of losing frames.
#include <CLI/CLI.hpp>
#include <Eigen/LU>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "fgm.pb.h"
#include "fgmcal/cal_file.h"
#include "fgmcal/cal_math.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/fgm_header.h"
#include "fgmcal/iso_time.h"
#include "fgmcal/probe.h"
#include "fgmcal/sim_chain.h"
#include "fgmcal/zmq_transport.h"

namespace pb = themis::fgm::v1;

int main(int argc, char** argv) {
  CLI::App app{"fgm-sim: publish simulated raw THEMIS FGM frames (RawFrame) for fgmcald"};
  std::string output = "tcp://127.0.0.1:7600", cal_dir = "cal", probe_arg = "tha", datatype = "fgl", start = "";
  std::vector<double> field = {-18.25, 42.5, -27.125};
  double spin = 3.0, rate = 4.0, wait_s = 10.0, speed = 1.0;
  unsigned filter = 2, range = 8, mode = 0, avg_mode = 2, subscribers = 1;
  size_t per_frame = 128, frames = 0;
  uint64_t first_seq = 0;
  bool max_speed = false, with_header = false, quiet = false;
  app.add_option("--output", output, "Endpoint to bind (XPUB)");
  app.add_option("--cal-dir", cal_dir, "Directory with th?_fgmcal.txt used for the inverse chain");
  std::vector<std::string> probe_choices = fgmcal::probe_name_list();
  probe_choices.emplace_back("all");
  app.add_option("--probe", probe_arg, "tha..the or all")->check(CLI::IsMember(probe_choices));
  app.add_option("--field", field, "B in DSL, nT (three values)")->expected(3);
  app.add_option("--spin-period", spin, "Spin period, s")->check(CLI::PositiveNumber);
  app.add_option("--rate", rate, "Sample rate, Hz (fgl; fgh=128, fge=8)")->check(CLI::PositiveNumber);
  app.add_option("--datatype", datatype, fgmcal::kDataTypeNames.choices())
      ->check(CLI::IsMember(fgmcal::kDataTypeNames.names()));
  app.add_option("--filter", filter, "Header filter mode")->check(CLI::Range(0, 3));
  app.add_option("--averaging-mode", avg_mode, "Filter mode that means on-board averaging")->check(CLI::Range(0, 3));
  app.add_option("--range", range, "Header range")->check(CLI::Range(0, 15));
  app.add_option("--mode", mode, "Header mode (0 = standard)")->check(CLI::Range(0, 3));
  app.add_option("--samples-per-frame", per_frame, "Samples per frame")->check(CLI::Range(1, 1 << 22));
  app.add_option("--frames", frames, "Frames per probe (0 = until stopped)");
  app.add_option("--first-sequence", first_seq, "Sequence number of the first frame");
  app.add_option("--start", start, "Time of the first sample (ISO or unix seconds; default now)");
  app.add_flag("--max", max_speed, "As fast as the receiver takes it (default: real time)");
  app.add_option("--speed", speed, "Real-time factor (ignored with --max)")->check(CLI::PositiveNumber);
  app.add_flag("--header", with_header, "Attach the 16-byte FGM header to each frame");
  app.add_option("--wait-subscribers", wait_s, "Seconds to wait for subscribers before sending");
  app.add_option("--subscribers", subscribers, "Subscriptions to wait for");
  app.add_flag("--quiet", quiet, "No summary line");
  FGMCAL_CLI_PARSE(app, argc, argv);

  const auto type = *fgmcal::parse_data_type(datatype);
  if (type != fgmcal::DataType::kFgl) rate = fgmcal::sample_rate_for(type, 0);
  unsigned rate_code = 0;
  if (type == fgmcal::DataType::kFgl) {
    const double lc = std::log2(rate) - 2;
    if (std::abs(lc - std::round(lc)) > 1e-12 || lc < 0 || lc > 7) {
      if (with_header) {
        std::fprintf(stderr, "fgm-sim: error: --header needs an fgl rate of 4..512 Hz, a power of two\n");
        return 2;
      }
    } else {
      rate_code = static_cast<unsigned>(std::lround(lc));
    }
  }
  double t0 = std::floor(std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
  if (!start.empty()) {
    char* end = nullptr;
    const double v = std::strtod(start.c_str(), &end);
    if (end && *end == '\0')
      t0 = v;
    else if (auto t = fgmcal::parse_iso_time(start))
      t0 = *t;
    else {
      std::fprintf(stderr, "fgm-sim: error: --start '%s' is not a time\n", start.c_str());
      return 2;
    }
  }

  std::vector<int> probes;
  std::vector<fgmcal::CalFile> cals(fgmcal::kNumProbes);
  for (size_t p = 0; p < fgmcal::kNumProbes; ++p) {
    if (probe_arg != "all" && probe_arg != fgmcal::kProbeNames[p]) continue;
    const std::string path = fgmcal::cal_file_path(cal_dir, p);
    auto cal = fgmcal::CalFile::load(path);
    if (!cal.is_ok()) {
      if (probe_arg == "all") {
        std::fprintf(stderr, "fgm-sim: skipping %s: %s\n", fgmcal::kProbeNames[p], cal.status().message().c_str());
        continue;
      }
      std::fprintf(stderr, "fgm-sim: error: %s\n", cal.status().message().c_str());
      return 1;
    }
    cals[p] = std::move(cal.value());
    probes.push_back(static_cast<int>(p));
  }
  if (probes.empty()) {
    std::fprintf(stderr, "fgm-sim: error: no probe has a cal file in %s\n", cal_dir.c_str());
    return 1;
  }

  zmq::context_t ctx(1);
  fgmcal::transport::SocketOptions so;
  so.bind = true;
  so.nodrop = true;
  so.hwm = 1000;
  so.linger_ms = 10000;
  auto sock = fgmcal::transport::make_socket(ctx, zmq::socket_type::xpub, output, so);
  if (!sock.is_ok()) {
    std::fprintf(stderr, "fgm-sim: error: %s\n", sock.status().message().c_str());
    return 1;
  }
  zmq::socket_t& s = sock.value();
  // Verbose: every subscriber's subscription is seen, not just the first per topic.
  s.set(zmq::sockopt::xpub_verbose, 1);
  // Wait for subscriptions (XPUB receives them), so nothing is sent into the void.
  const unsigned subs = fgmcal::transport::wait_for_subscribers(s, subscribers, wait_s);
  if (subs < subscribers) {
    std::fprintf(stderr, "fgm-sim: error: only %u of %u subscribers after %.1f s on %s\n", subs, subscribers, wait_s,
                 output.c_str());
    return 1;
  }

  const fgmcal::CalOptions copts{fgmcal::FilterModel::kSeed, fgmcal::KrMode::kHeader, avg_mode};
  fgmcal::SampleParams sp;
  sp.type = type;
  sp.rate_hz = rate;
  sp.filter = static_cast<uint8_t>(filter);
  sp.mode = 0;
  const bool averaged = fgmcal::filter_applies(copts, sp);
  fgmcal::SimParams simp;
  simp.dsl = Eigen::Vector3d(field[0], field[1], field[2]);
  simp.spin_period = spin;
  simp.rate_hz = rate;
  simp.phase_t0 = t0;
  simp.range = range;
  simp.averaged = averaged;
  std::vector<std::unique_ptr<fgmcal::SimChain>> chains(fgmcal::kNumProbes);
  for (int p : probes)
    chains[static_cast<size_t>(p)] = std::make_unique<fgmcal::SimChain>(cals[static_cast<size_t>(p)], simp);
  pb::RawFrame f;
  std::string payload;
  uint64_t sent = 0;
  const auto wall0 = std::chrono::steady_clock::now();
  for (size_t k = 0; frames == 0 || k < frames; ++k) {
    const double ft0 = t0 + static_cast<double>(k * per_frame) / rate;
    if (!max_speed) {
      std::this_thread::sleep_until(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                std::chrono::duration<double>((ft0 - t0) / speed)));
    }
    for (int p : probes) {
      f.Clear();
      f.set_probe(fgmcal::kProbeNames[static_cast<size_t>(p)]);
      f.set_datatype(static_cast<pb::DataType>(type));
      f.set_sequence(first_seq + k);
      f.set_start_time(ft0);
      f.set_sample_rate(with_header ? 0.0 : rate);
      f.set_range(range);
      f.set_mode(mode);
      f.set_filter(filter);
      f.set_spin_period(spin);
      f.set_sun_pulse_time(t0);
      if (with_header) {
        fgmcal::FgmHeader h;
        h.apid = type == fgmcal::DataType::kFgh ? 0x461 : 0x460;
        h.filter_mode = static_cast<uint8_t>(filter);
        h.mode = static_cast<uint8_t>(mode);
        h.range[0] = h.range[1] = h.range[2] = static_cast<uint8_t>(range);
        h.rate_code = static_cast<uint8_t>(rate_code);
        uint8_t hb[16];
        h.encode(hb);
        f.set_header(hb, 16);
      }
      for (size_t i = 0; i < per_frame; ++i) {
        const auto c = chains[static_cast<size_t>(p)]->counts(ft0 + static_cast<double>(i) / rate);
        f.add_b1(c[0]);
        f.add_b2(c[1]);
        f.add_b3(c[2]);
      }
      f.SerializeToString(&payload);
      const std::string topic = f.probe();
      while (fgmcal::transport::send_two_part(s, topic, payload.data(), payload.size()) ==
             fgmcal::transport::SendStatus::kWouldBlock) {
        std::this_thread::sleep_for(std::chrono::microseconds(50));
      }
      ++sent;
    }
  }
  if (!quiet) std::fprintf(stderr, "fgm-sim: sent %llu frames\n", static_cast<unsigned long long>(sent));
  return 0;
}
