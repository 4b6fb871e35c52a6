// fgm-replay: publishes a recording, or the mission's L1 FGM CDF as RawFrames
// (l1_frames.h), with its original pacing, scaled, or as fast as the receiver
// takes it. At --speed max nothing is lost: it waits for
// subscribers and uses a NODROP publisher, so a slow receiver pushes back.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <span>
#include <thread>
#include <tuple>
#include <zmq.hpp>

#include "fgm.pb.h"
#include "fgmcal/cdf.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/iso_time.h"
#include "fgmcal/l1_fgm.h"
#include "fgmcal/l1_frames.h"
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

// An L1 CDF's frames in memory, read like a recording (every data type, merged in time order).
class L1Source {
 public:
  static fgmcal::Result<L1Source> open(const std::string& path, const std::string& probe, size_t frame_samples) {
    auto f = fgmcal::cdf::CdfFile::open(path);
    if (!f.is_ok()) return f.status();
    auto series = fgmcal::read_l1_fgm(f.value(), probe, std::nullopt);
    if (!series.is_ok()) return series.status();
    L1Source s;
    for (const auto& one : series.value()) {
      auto frames = fgmcal::l1_to_frames(one, probe, frame_samples);
      s.frames_.insert(s.frames_.end(), std::make_move_iterator(frames.begin()), std::make_move_iterator(frames.end()));
    }
    std::stable_sort(s.frames_.begin(), s.frames_.end(),
                     [](const auto& a, const auto& b) { return a.recv_time < b.recv_time; });
    return s;
  }
  bool next(fgmcal::RecordingFrame* f) {
    if (at_ >= frames_.size()) return false;
    *f = frames_[at_++];
    return true;
  }
  void rewind() { at_ = 0; }
  fgmcal::RecordingKind kind() const { return fgmcal::RecordingKind::kRaw; }
  size_t size() const { return frames_.size(); }

 private:
  std::vector<fgmcal::RecordingFrame> frames_;
  size_t at_ = 0;
};

struct ReplayArgs {
  std::string file, output = "tcp://127.0.0.1:7600", speed = "realtime", from, to;
  std::vector<std::string> probes;
  bool loop = false, connect = false;
  double wait_s = 10;
  unsigned subscribers = 1;
  size_t frame_samples = 4096;
};

void add_flags(CLI::App& app, ReplayArgs& a) {
  app.add_option("file", a.file,
                 "Recording, or an L1 FGM CDF th?_l1_fgm_*.cdf (by content; probe from the name, else one --probe): "
                 "its packets as RawFrames with their headers, cut where the header in force changes")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--frame-samples", a.frame_samples, "L1 CDF: at most this many samples a frame")
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--output", a.output,
                 "Endpoint (binds; --connect to connect to a bound input such as fgmcald --input-bind)");
  app.add_flag("--connect", a.connect, "Connect instead of bind");
  app.add_option("--speed", a.speed, "realtime | <factor> | max");
  app.add_option("--from", a.from, "Skip frames whose data time is before this ISO time");
  app.add_option("--to", a.to, "Stop at frames whose data time is after this ISO time");
  app.add_option("--probe", a.probes, "Only these probes");
  app.add_flag("--loop", a.loop, "Start again at the end");
  app.add_option("--wait-subscribers", a.wait_s, "Seconds to wait for subscribers (bind mode)");
  app.add_option("--subscribers", a.subscribers, "Subscriptions to wait for (bind mode)");
}

// What to send and how fast, from the flags.
struct Selection {
  bool max = false;     // as fast as the receiver takes it
  double factor = 1.0;  // real-time factor otherwise
  double from = -INFINITY, to = INFINITY;
  std::set<std::string> probes;  // empty: all
};

// Returns the selection, or false after saying on stderr which flag is wrong.
bool parse_selection(const ReplayArgs& a, Selection* sel) {
  sel->max = a.speed == "max";
  if (!sel->max && a.speed != "realtime") {
    char* end = nullptr;
    sel->factor = std::strtod(a.speed.c_str(), &end);
    if (!end || *end != '\0' || !(sel->factor > 0) || !std::isfinite(sel->factor)) {
      std::fprintf(stderr, "fgm-replay: error: --speed '%s' is not realtime, a factor > 0 or max\n", a.speed.c_str());
      return false;
    }
  }
  for (const auto& [flag, text, out] :
       {std::tuple{"--from", &a.from, &sel->from}, std::tuple{"--to", &a.to, &sel->to}}) {
    if (text->empty()) continue;
    const auto t = fgmcal::parse_iso_time(*text);
    if (!t) {
      std::fprintf(stderr, "fgm-replay: error: %s '%s' is not an ISO time\n", flag, text->c_str());
      return false;
    }
    *out = *t;
  }
  sel->probes = std::set<std::string>(a.probes.begin(), a.probes.end());
  return true;
}

// The publisher: bound (waiting for `subscribers`) or connected. Returns
// false after saying why on stderr.
bool open_output(zmq::context_t& ctx, const ReplayArgs& a, zmq::socket_t* out) {
  fgmcal::transport::SocketOptions so;
  so.bind = !a.connect;
  so.nodrop = true;
  // At the end of a recording a 30 s linger lets slow subscribers take the
  // last frames. --loop has no end (only a signal stops it), so 1 s: libzmq
  // copies the linger into each connection's session when it is made, so
  // lowering it on the socket at the signal does not shorten the wait of a
  // connection already open (under ASan the exit took 30 s about 1 run in 8).
  so.linger_ms = a.loop ? 1000 : 30000;
  so.xpub_verbose = true;  // count every subscriber, not one per topic
  auto sock =
      fgmcal::transport::make_socket(ctx, a.connect ? zmq::socket_type::pub : zmq::socket_type::xpub, a.output, so);
  if (!sock.is_ok()) return std::fprintf(stderr, "fgm-replay: error: %s\n", sock.status().message().c_str()), false;
  *out = std::move(sock.value());
  if (a.connect) {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let the connection and subscription settle
    return true;
  }
  const unsigned subs = fgmcal::transport::wait_for_subscribers(*out, a.subscribers, a.wait_s, &g_stop);
  if (subs < a.subscribers) {
    std::fprintf(stderr, "fgm-replay: error: only %u of %u subscribers after %.1f s\n", subs, a.subscribers, a.wait_s);
    return false;
  }
  return true;
}

// On a terminal, at most every 250 ms: frames sent, data time, rate and ETA.
class Progress {
 public:
  explicit Progress(uint64_t total) : total_(total) {}
  void frame_sent(uint64_t sent, uint64_t seen, double data_t) {
    if (!tty_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ <= std::chrono::milliseconds(250)) return;
    last_ = now;
    const double el = std::chrono::duration<double>(now - t0_).count();
    const double rate = el > 0 ? static_cast<double>(sent) / el : 0;
    const uint64_t pos = total_ ? seen % total_ : 0;
    const double left = rate > 0 ? static_cast<double>(total_ - pos) / rate : 0.0;
    std::fprintf(stderr, "\rfgm-replay: %llu/%llu frames, data time %s, %.0f frames/s, ETA %.0f s   ",
                 static_cast<unsigned long long>(sent), static_cast<unsigned long long>(total_),
                 fgmcal::format_iso_time(data_t).c_str(), rate, left);
  }
  void done() const {
    if (tty_) std::fputc('\n', stderr);
  }

 private:
  const uint64_t total_;
  const bool tty_ = isatty(STDERR_FILENO) != 0;
  const std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_ = t0_;
};

// One pass over the recording: the selected frames, paced. Returns frames sent.
template <typename Source>
uint64_t replay_pass(Source& reader, const Selection& sel, zmq::socket_t& s, Progress& progress, uint64_t sent,
                     uint64_t* seen) {
  reader.rewind();
  bool first = true;
  double rec0 = 0;
  const auto pass0 = std::chrono::steady_clock::now();
  fgmcal::RecordingFrame f;
  std::string probe;
  while (!g_stop.load() && reader.next(&f)) {
    ++*seen;
    double t = 0;
    if (!frame_info(reader.kind(), f.payload, &probe, &t)) continue;
    if (!sel.probes.empty() && !sel.probes.count(probe)) continue;
    if (t < sel.from) continue;
    if (t > sel.to) break;
    if (first) {
      rec0 = f.recv_time;
      first = false;
    }
    if (!sel.max) {
      const double due = (f.recv_time - rec0) / sel.factor;
      std::this_thread::sleep_until(
          pass0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(due)));
    }
    const std::string_view topic = f.topic.empty() ? std::string_view(probe) : std::string_view(f.topic);
    while (fgmcal::transport::send_two_part(s, topic, f.payload.data(), f.payload.size()) ==
               fgmcal::transport::SendStatus::kWouldBlock &&
           !g_stop.load()) {
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
    progress.frame_sent(++sent, *seen, t);
  }
  return sent;
}

template <typename Source>
int publish(const ReplayArgs& a, const Selection& sel, Source& reader, uint64_t total);

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fgm-replay: publish a recording (RawFrame or SslFrame stream)"};
  ReplayArgs a;
  add_flags(app, a);
  FGMCAL_CLI_PARSE(app, argc, argv);
  Selection sel;
  if (!parse_selection(a, &sel)) return 2;
  if (fgmcal::cdf::file_looks_like_cdf(a.file)) {
    std::string probe = fgmcal::probe_from_l1_name(a.file);
    if (probe.empty() && a.probes.size() == 1) probe = a.probes[0];
    if (probe.empty())
      return std::fprintf(stderr, "fgm-replay: error: %s: name the probe (th?_l1_fgm_*.cdf or one --probe)\n",
                          a.file.c_str()),
             1;
    auto src = L1Source::open(a.file, probe, a.frame_samples);
    if (!src.is_ok()) return std::fprintf(stderr, "fgm-replay: error: %s\n", src.status().message().c_str()), 1;
    return publish(a, sel, src.value(), src.value().size());
  }
  // A file named *.cdf whose first bytes are not a CDF's is a broken CDF, not a recording (issue 37).
  if (a.file.size() > 4 &&
      (a.file.compare(a.file.size() - 4, 4, ".cdf") == 0 || a.file.compare(a.file.size() - 4, 4, ".CDF") == 0))
    return std::fprintf(stderr,
                        "fgm-replay: error: %s: not a CDF file (its first bytes are not a CDF's magic number)\n",
                        a.file.c_str()),
           1;
  auto reader = fgmcal::RecordingReader::open(a.file);
  if (!reader.is_ok()) return std::fprintf(stderr, "fgm-replay: error: %s\n", reader.status().message().c_str()), 1;
  // Count frames up front for the progress display / ETA.
  uint64_t total = 0;
  {
    fgmcal::RecordingFrame f;
    while (reader.value().next(&f)) ++total;
    if (reader.value().torn_tail()) std::fprintf(stderr, "fgm-replay: %s\n", reader.value().tail_message().c_str());
    reader.value().rewind();
  }
  return publish(a, sel, reader.value(), total);
}

namespace {

template <typename Source>
int publish(const ReplayArgs& a, const Selection& sel, Source& reader, uint64_t total) {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  zmq::context_t ctx(1);
  zmq::socket_t s;
  if (!open_output(ctx, a, &s)) return 1;
  Progress progress(total);
  uint64_t sent = 0, seen = 0;
  do {
    sent = replay_pass(reader, sel, s, progress, sent, &seen);
  } while (a.loop && !g_stop.load());
  // Stopped by a signal the operator wants the tool gone: a shorter linger for
  // what is still unsent (connections made before keep the linger they had).
  if (g_stop.load()) {
    const int linger_ms = 1000;
    zmq_setsockopt(s.handle(), ZMQ_LINGER, &linger_ms, sizeof linger_ms);  // C API: no exception
  }
  progress.done();
  std::fprintf(stderr, "fgm-replay: %llu frames published from %s\n", static_cast<unsigned long long>(sent),
               a.file.c_str());
  return 0;
}

}  // namespace
