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
#include <optional>
#include <thread>
#include <variant>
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

namespace {

struct SimArgs {
  std::string output = "tcp://127.0.0.1:7600", cal_dir = "cal", probe = "tha", datatype = "fgl", start;
  std::vector<double> field = {-18.25, 42.5, -27.125};
  double spin = 3.0, rate = 4.0, wait_s = 10.0, speed = 1.0;
  unsigned filter = 2, range = 8, mode = 0, avg_mode = 2, subscribers = 1;
  size_t per_frame = 128, frames = 0;
  uint64_t first_seq = 0;
  bool max_speed = false, with_header = false, quiet = false;
};

void add_flags(CLI::App& app, SimArgs& a) {
  app.add_option("--output", a.output, "Endpoint to bind (XPUB)");
  app.add_option("--cal-dir", a.cal_dir, "Directory with th?_fgmcal.txt used for the inverse chain");
  std::vector<std::string> probe_choices = fgmcal::probe_name_list();  // IsMember keeps its own copy
  probe_choices.emplace_back("all");
  app.add_option("--probe", a.probe, "tha..the or all")->check(CLI::IsMember(probe_choices));
  app.add_option("--field", a.field, "B in DSL, nT (three values)")->expected(3);
  app.add_option("--spin-period", a.spin, "Spin period, s")->check(CLI::PositiveNumber);
  app.add_option("--rate", a.rate, "Sample rate, Hz (fgl; fgh=128, fge=8)")->check(CLI::PositiveNumber);
  app.add_option("--datatype", a.datatype, fgmcal::kDataTypeNames.choices())
      ->check(CLI::IsMember(fgmcal::kDataTypeNames.names()));
  app.add_option("--filter", a.filter, "Header filter mode")->check(CLI::Range(0, 3));
  app.add_option("--averaging-mode", a.avg_mode, "Filter mode that means on-board averaging")->check(CLI::Range(0, 3));
  app.add_option("--range", a.range, "Header range")->check(CLI::Range(0, 15));
  app.add_option("--mode", a.mode, "Header mode (0 = standard)")->check(CLI::Range(0, 3));
  app.add_option("--samples-per-frame", a.per_frame, "Samples per frame")->check(CLI::Range(1, 1 << 22));
  app.add_option("--frames", a.frames, "Frames per probe (0 = until stopped)");
  app.add_option("--first-sequence", a.first_seq, "Sequence number of the first frame");
  app.add_option("--start", a.start, "Time of the first sample (ISO or unix seconds; default now)");
  app.add_flag("--max", a.max_speed, "As fast as the receiver takes it (default: real time)");
  app.add_option("--speed", a.speed, "Real-time factor (ignored with --max)")->check(CLI::PositiveNumber);
  app.add_flag("--header", a.with_header, "Attach the 16-byte FGM header to each frame");
  app.add_option("--wait-subscribers", a.wait_s, "Seconds to wait for subscribers before sending");
  app.add_option("--subscribers", a.subscribers, "Subscriptions to wait for");
  app.add_flag("--quiet", a.quiet, "No summary line");
}

// The first sample's time: --start as unix seconds or ISO, else this second.
std::optional<double> start_time(const std::string& start) {
  if (start.empty()) {
    return std::floor(std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count());
  }
  char* end = nullptr;
  const double v = std::strtod(start.c_str(), &end);
  if (end && *end == '\0') return v;
  return fgmcal::parse_iso_time(start);
}

// The cal file of each probe asked for; with "all", probes without one are
// skipped (said on stderr). Returns the probes to simulate, or an exit code.
std::variant<std::vector<int>, int> load_cals(const SimArgs& a, std::vector<fgmcal::CalFile>& cals) {
  std::vector<int> probes;
  for (size_t p = 0; p < fgmcal::kNumProbes; ++p) {
    if (a.probe != "all" && a.probe != fgmcal::kProbeNames[p]) continue;
    auto cal = fgmcal::CalFile::load(fgmcal::cal_file_path(a.cal_dir, p));
    if (!cal.is_ok()) {
      if (a.probe == "all") {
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
    std::fprintf(stderr, "fgm-sim: error: no probe has a cal file in %s\n", a.cal_dir.c_str());
    return 1;
  }
  return probes;
}

// Frame k of `probe`: the header fields, and the counts of its samples from the inverse chain.
void fill_frame(pb::RawFrame& f, const SimArgs& a, fgmcal::DataType type, unsigned rate_code, int probe, size_t k,
                double t0, double ft0, const fgmcal::SimChain& chain) {
  f.Clear();
  f.set_probe(fgmcal::kProbeNames[static_cast<size_t>(probe)]);
  f.set_datatype(static_cast<pb::DataType>(type));
  f.set_sequence(a.first_seq + k);
  f.set_start_time(ft0);
  f.set_sample_rate(a.with_header ? 0.0 : a.rate);
  f.set_range(a.range);
  f.set_mode(a.mode);
  f.set_filter(a.filter);
  f.set_spin_period(a.spin);
  f.set_sun_pulse_time(t0);
  if (a.with_header) {
    fgmcal::FgmHeader h;
    h.apid = type == fgmcal::DataType::kFgh ? 0x461 : 0x460;
    h.filter_mode = static_cast<uint8_t>(a.filter);
    h.mode = static_cast<uint8_t>(a.mode);
    h.range[0] = h.range[1] = h.range[2] = static_cast<uint8_t>(a.range);
    h.rate_code = static_cast<uint8_t>(rate_code);
    uint8_t hb[16];
    h.encode(hb);
    f.set_header(hb, 16);
  }
  for (size_t i = 0; i < a.per_frame; ++i) {
    const auto c = chain.counts(ft0 + static_cast<double>(i) / a.rate);
    f.add_b1(c[0]);
    f.add_b2(c[1]);
    f.add_b3(c[2]);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fgm-sim: publish simulated raw THEMIS FGM frames (RawFrame) for fgmcald"};
  SimArgs a;
  add_flags(app, a);
  FGMCAL_CLI_PARSE(app, argc, argv);

  const auto type = *fgmcal::parse_data_type(a.datatype);
  if (type != fgmcal::DataType::kFgl) a.rate = fgmcal::sample_rate_for(type, 0);
  unsigned rate_code = 0;
  if (type == fgmcal::DataType::kFgl) {
    const double lc = std::log2(a.rate) - 2;
    if (std::abs(lc - std::round(lc)) > 1e-12 || lc < 0 || lc > 7) {
      if (a.with_header) {
        std::fprintf(stderr, "fgm-sim: error: --header needs an fgl rate of 4..512 Hz, a power of two\n");
        return 2;
      }
    } else {
      rate_code = static_cast<unsigned>(std::lround(lc));
    }
  }
  const std::optional<double> start = start_time(a.start);
  if (!start) {
    std::fprintf(stderr, "fgm-sim: error: --start '%s' is not a time\n", a.start.c_str());
    return 2;
  }
  const double t0 = *start;
  std::vector<fgmcal::CalFile> cals(fgmcal::kNumProbes);
  auto loaded = load_cals(a, cals);
  if (const int* rc = std::get_if<int>(&loaded)) return *rc;
  const std::vector<int> probes = std::get<std::vector<int>>(loaded);

  zmq::context_t ctx(1);
  fgmcal::transport::SocketOptions so;
  so.bind = true;
  so.nodrop = true;
  so.xpub_verbose = true;  // every subscriber's subscription is seen, not just the first per topic
  so.hwm = 1000;
  so.linger_ms = 10000;
  auto sock = fgmcal::transport::make_socket(ctx, zmq::socket_type::xpub, a.output, so);
  if (!sock.is_ok()) {
    std::fprintf(stderr, "fgm-sim: error: %s\n", sock.status().message().c_str());
    return 1;
  }
  zmq::socket_t& s = sock.value();
  // Wait for subscriptions (XPUB receives them), so nothing is sent into the void.
  const unsigned subs = fgmcal::transport::wait_for_subscribers(s, a.subscribers, a.wait_s);
  if (subs < a.subscribers) {
    std::fprintf(stderr, "fgm-sim: error: only %u of %u subscribers after %.1f s on %s\n", subs, a.subscribers,
                 a.wait_s, a.output.c_str());
    return 1;
  }

  const fgmcal::CalOptions copts{fgmcal::FilterModel::kSeed, fgmcal::KrMode::kHeader, a.avg_mode};
  fgmcal::SampleParams sp;
  sp.type = type;
  sp.rate_hz = a.rate;
  sp.filter = static_cast<uint8_t>(a.filter);
  sp.mode = 0;
  fgmcal::SimParams simp;
  simp.dsl = Eigen::Vector3d(a.field[0], a.field[1], a.field[2]);
  simp.spin_period = a.spin;
  simp.rate_hz = a.rate;
  simp.phase_t0 = t0;
  simp.range = a.range;
  simp.averaged = fgmcal::filter_applies(copts, sp);
  std::vector<std::unique_ptr<fgmcal::SimChain>> chains(fgmcal::kNumProbes);
  for (int p : probes)
    chains[static_cast<size_t>(p)] = std::make_unique<fgmcal::SimChain>(cals[static_cast<size_t>(p)], simp);
  pb::RawFrame f;
  std::string payload;
  uint64_t sent = 0;
  const auto wall0 = std::chrono::steady_clock::now();
  for (size_t k = 0; a.frames == 0 || k < a.frames; ++k) {
    const double ft0 = t0 + static_cast<double>(k * a.per_frame) / a.rate;
    if (!a.max_speed) {
      std::this_thread::sleep_until(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                std::chrono::duration<double>((ft0 - t0) / a.speed)));
    }
    for (int p : probes) {
      fill_frame(f, a, type, rate_code, p, k, t0, ft0, *chains[static_cast<size_t>(p)]);
      f.SerializeToString(&payload);
      while (fgmcal::transport::send_two_part(s, f.probe(), payload.data(), payload.size()) ==
             fgmcal::transport::SendStatus::kWouldBlock) {
        std::this_thread::sleep_for(std::chrono::microseconds(50));
      }
      ++sent;
    }
  }
  if (!a.quiet) std::fprintf(stderr, "fgm-sim: sent %llu frames\n", static_cast<unsigned long long>(sent));
  return 0;
}
