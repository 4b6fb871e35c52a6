// fgmcald: the streaming calibration daemon. A thin shell: parse the
// configuration, build the pipeline, run, stop on SIGINT/SIGTERM.
#include <malloc.h>
#include <signal.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>

#include "fgmcal/curve_auth.h"
#include "fgmcal/daemon_config.h"
#include "fgmcal/exit_codes.h"
#include "fgmcal/liveness.h"
#include "fgmcal/metrics_server.h"
#include "fgmcal/pipeline.h"
#include "fgmcal/version.h"

namespace {

// spdlog level -> the syslog priority journald reads from a "<N>" prefix.
class JournalPriority : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&, spdlog::memory_buf_t& dest) override {
    int prio = 6;  // info
    switch (msg.level) {
      case spdlog::level::trace:
      case spdlog::level::debug:
        prio = 7;
        break;
      case spdlog::level::info:
        prio = 6;
        break;
      case spdlog::level::warn:
        prio = 4;
        break;
      case spdlog::level::err:
        prio = 3;
        break;
      case spdlog::level::critical:
        prio = 2;
        break;
      default:
        break;
    }
    const char text[3] = {'<', static_cast<char>('0' + prio), '>'};
    dest.append(text, text + 3);
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<JournalPriority>(); }
};

void write_stats(const std::string& path, const std::string& json) {
  if (path.empty()) return;
  // Write-then-rename: a reader never sees a half-written file.
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << json << "\n";
    if (!f) return;
  }
  std::rename(tmp.c_str(), path.c_str());
}

// The command line: every setting lands in `f` (load_daemon_config lays it
// over the file); allowed values come from the name tables.
void add_flags(CLI::App& app, fgmcal::DaemonFlags& f) {
  app.add_option("--config", f.config_path, "TOML configuration (default: the embedded one)")->check(CLI::ExistingFile);
  app.add_option("--input", f.input, "Input endpoint (SUB), e.g. tcp://127.0.0.1:7600");
  app.add_flag("--input-bind", f.input_bind, "Bind the input socket instead of connecting");
  app.add_option("--output", f.output, "Output endpoint (PUB, binds)");
  app.add_option("--cal-dir", f.cal_dir, "Directory holding th?_fgmcal.txt");
  app.add_option("--profile", f.profile,
                 "seed (the document's choices) | spedas (the mission's default processing: filter model spedas, "
                 "kr fixed, its conventions, DAC correction); the single options below override it")
      ->check(CLI::IsMember(fgmcal::kProfileNames.names()));
  app.add_option("--filter-model", f.filter_model, fgmcal::kFilterModelNames.choices() + " (overrides the profile's)")
      ->check(CLI::IsMember(fgmcal::kFilterModelNames.names()));
  app.add_option("--kr", f.kr, fgmcal::kKrModeNames.choices() + " (overrides the profile's)")
      ->check(CLI::IsMember(fgmcal::kKrModeNames.names()));
  app.add_option("--dac-correction", f.dac, "DAC non-linearity correction on | off (overrides the profile's)")
      ->check(CLI::IsMember(fgmcal::kSwitchNames.names()));
  app.add_option("--spin-tone", f.spin_tone,
                 "Live spin-tone estimate subtracted from SSL x, y: on | off (overrides the profile's; spedas: on)")
      ->check(CLI::IsMember(fgmcal::kSwitchNames.names()));
  app.add_option("--log-level", f.log_level, fgmcal::kLogLevelNames.choices())
      ->check(CLI::IsMember(fgmcal::kLogLevelNames.names()));
  app.add_option("--policy", f.policy, "Full-ring policy: " + fgmcal::kOverflowPolicyNames.choices())
      ->check(CLI::IsMember(fgmcal::kOverflowPolicyNames.names()));
  app.add_option("--stats-file", f.stats_file, "Write JSON counters here every interval and at exit");
  app.add_option("--stats-interval", f.stats_interval_s, "Seconds between counter lines")->check(CLI::PositiveNumber);
  app.add_option("--ring-slots", f.ring_slots, "Frames the ring holds")->check(CLI::Range(1, 65536));
  app.add_option("--max-samples", f.max_samples, "Largest frame accepted (samples)")->check(CLI::Range(1, 1 << 22));
  app.add_flag("--null-forwarder", f.null_forwarder,
               "Benchmark baseline: same sockets/decode/encode, counts copied out uncalibrated");
  app.add_option("--probes", f.probes, "Subscribe to these probes only (a shard)")
      ->delimiter(',')
      ->check(CLI::IsMember(fgmcal::probe_name_list()));
  app.add_flag("--output-connect", f.output_connect, "Connect the output instead of binding (to a proxy's XSUB)");
  app.add_option("--metrics", f.metrics, "Serve /metrics and /healthz on ADDRESS:PORT (e.g. 127.0.0.1:9464)");
}

// `fgmcald keygen`: a new key pair under `prefix`; prints the public key.
int run_keygen(const std::string& prefix, bool force) {
  auto k = fgmcal::generate_curve_keypair();
  fgmcal::Status st = k.is_ok() ? fgmcal::write_curve_keypair(k.value(), prefix, force) : k.status();
  if (!st.is_ok()) {
    std::fprintf(stderr, "fgmcald: error: %s\n", st.message().c_str());
    return 1;
  }
  std::printf("%s\n", k.value().public_key.c_str());
  std::fprintf(stderr, "fgmcald keygen: wrote %s.key and %s.pub\n", prefix.c_str(), prefix.c_str());
  return 0;
}

std::shared_ptr<spdlog::logger> make_logger(const fgmcal::DaemonConfig& c) {
  auto log = spdlog::stderr_color_mt("fgmcald");
  log->set_level(spdlog::level::from_str(c.log_level));
  if (std::getenv("JOURNAL_STREAM")) {
    // Under systemd, stderr goes to the journal: a "<N>" syslog priority
    // prefix per line (sd-daemon(3)) gives each line its level there, and the
    // journal adds the timestamp itself.
    auto fmt = std::make_unique<spdlog::pattern_formatter>();
    fmt->add_flag<JournalPriority>('*').set_pattern("%*%l [%n] %v");
    log->set_formatter(std::move(fmt));
  } else {
    log->set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ [%n] %v");
  }
  log->flush_on(spdlog::level::info);

  return log;
}

void log_started(spdlog::logger& log, const fgmcal::DaemonConfig& c, const fgmcal::Pipeline& pipeline) {
  log.info(
      "fgmcald {} started: input {} ({}), output {} ({}), cal dir {} ({} of 5 probes loaded), profile {}, "
      "filter model {}, kr {}, DAC correction {}, spin tone {}, spin harmonics {}, ring {} slots x {} samples, "
      "policy {}",
      FGMCAL_VERSION, c.input_endpoint, c.input_bind ? "bind" : "connect", c.output_endpoint,
      c.output_bind ? "bind" : "connect", c.cal_dir, pipeline.cal_files_loaded(), fgmcal::profile_name(c.cal.profile),
      fgmcal::filter_model_name(c.cal.filter_model), fgmcal::kKrModeNames.name(c.cal.kr_mode),
      fgmcal::kSwitchNames.name(c.cal.dac_correction), fgmcal::spin_tone_mode_name(c.cal.spin_tone),
      c.spin_harmonics.empty() ? std::string("off (no calibration.spin_harmonics)") : "from " + c.spin_harmonics,
      c.ring_slots, c.max_samples, fgmcal::overflow_policy_name(c.policy));
}

// Runs until SIGINT or SIGTERM (returned): a counters line and the stats file
// every stats interval, and, under a systemd watchdog, WATCHDOG=1 every third
// of WatchdogSec while the worker is alive (liveness.h: a wedged worker is
// restarted by the manager, an idle one is not).
int wait_for_stop(const sigset_t& sigs, const fgmcal::DaemonConfig& c, const fgmcal::Pipeline& pipeline,
                  fgmcal::Liveness& liveness, spdlog::logger& log) {
  uint64_t watchdog_usec = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
  auto next_kick = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration<double>(c.stats_interval_s);
  auto next = std::chrono::steady_clock::now() + period;
  while (true) {
    // Wake for the next stats line or the next watchdog kick, whichever is first
    // (a WatchdogSec= under 3 s needs kicks more often than once a second).
    auto wake = std::chrono::time_point_cast<std::chrono::steady_clock::duration>(next);
    if (watchdog) wake = std::min(wake, next_kick);
    const auto left = wake - std::chrono::steady_clock::now();
    const double secs = std::max(0.0, std::min(1.0, std::chrono::duration<double>(left).count()));
    timespec ts{static_cast<time_t>(secs),
                static_cast<long>((secs - static_cast<double>(static_cast<time_t>(secs))) * 1e9)};
    const int sig = sigtimedwait(&sigs, nullptr, &ts);
    if (sig == SIGINT || sig == SIGTERM) return sig;
    if (watchdog && std::chrono::steady_clock::now() >= next_kick) {
      if (liveness.worker_alive(nullptr)) sd_notify(0, "WATCHDOG=1");
      next_kick = std::chrono::steady_clock::now() + std::chrono::microseconds(watchdog_usec / 3);
    }
    if (std::chrono::steady_clock::now() >= next) {
      log.info("counters: {}", pipeline.counters().summary_line());
      write_stats(c.stats_file, pipeline.counters().to_json());
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fgmcald " FGMCAL_VERSION ": THEMIS FGM streaming calibration daemon (RawFrame in, SslFrame out)"};
  app.set_version_flag("--version", FGMCAL_VERSION);
  fgmcal::DaemonFlags f;
  bool print_default = false;
  add_flags(app, f);
  app.add_flag("--print-default-config", print_default, "Print the embedded default configuration and exit");
  std::string keygen_out;
  bool keygen_force = false;
  auto* keygen = app.add_subcommand("keygen", "Write a CURVE key pair: PREFIX.key (secret, 0600) and PREFIX.pub");
  keygen->add_option("--out", keygen_out, "File prefix, e.g. /etc/fgmcald/server")->required();
  keygen->add_flag("--force", keygen_force, "Replace an existing PREFIX.key / PREFIX.pub");
  FGMCAL_CLI_PARSE(app, argc, argv);
  if (keygen->parsed()) return run_keygen(keygen_out, keygen_force);
  if (print_default) {
    std::fputs(std::string(fgmcal::default_config_toml()).c_str(), stdout);
    return 0;
  }

  auto cfg = fgmcal::load_daemon_config(f, std::getenv("CREDENTIALS_DIRECTORY"));
  if (!cfg.is_ok()) {
    std::fprintf(stderr, "fgmcald: error: %s\n", cfg.status().message().c_str());
    return 2;
  }
  const fgmcal::DaemonConfig c = std::move(cfg.value());

  // libzmq mallocs every message; keeping freed memory in the heap (no trim,
  // no per-message mmap) avoids first-touch page faults on each large frame.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);

  auto log = make_logger(c);

  // Signals are taken synchronously by this thread (sigtimedwait), so no
  // handler runs inside the pipeline threads, which inherit the blocked mask.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);

  fgmcal::Pipeline pipeline(c);
  if (auto st = pipeline.start(); !st.is_ok()) {
    log->critical("start-up failed: {}", st.message());
    // A bad configured file or setting is a configuration error; a socket is a runtime one.
    return st.code() == fgmcal::Status::Code::kInvalidArgument ? fgmcal::kExitUsage : fgmcal::kExitRuntime;
  }
  if (c.null_forwarder) log->warn("NULL FORWARDER (benchmark baseline): output is NOT calibrated");
  fgmcal::Liveness liveness(pipeline.counters(), c.input_max_silence_s);
  std::unique_ptr<fgmcal::MetricsServer> metrics_server;
  if (c.metrics_enabled) {
    metrics_server = std::make_unique<fgmcal::MetricsServer>(
        pipeline.counters(), [&liveness](std::string* why) { return liveness.healthy(why); });
    if (auto st = metrics_server->start(c.metrics_address, c.metrics_port); !st.is_ok()) {
      log->critical("start-up failed: {}", st.message());
      pipeline.request_stop();
      pipeline.wait();
      return 1;
    }
    log->info("metrics on http://{}:{}/metrics (and /healthz)", c.metrics_address, metrics_server->port());
  }
  // systemd Type=notify: READY once the sockets are up; WATCHDOG only while the worker is alive.
  sd_notifyf(0, "READY=1\nSTATUS=calibrating: input %s, output %s", c.input_endpoint.c_str(),
             c.output_endpoint.c_str());
  log_started(*log, c, pipeline);
  const int sig = wait_for_stop(sigs, c, pipeline, liveness, *log);
  log->info("{} received: stopping input, draining the ring", sig == SIGINT ? "SIGINT" : "SIGTERM");
  sd_notify(0, "STOPPING=1\nSTATUS=draining");
  pipeline.request_stop();
  pipeline.wait();
  if (metrics_server) metrics_server->stop();
  if (const uint64_t lost = pipeline.counters().shutdown_undelivered.load(std::memory_order_relaxed)) {
    log->warn("shutdown: {} accepted frames could not be delivered within shutdown.timeout_s = {} s (slow subscribers)",
              lost, c.shutdown_timeout_s);
  }
  log->info("final counters: {}", pipeline.counters().summary_line());
  write_stats(c.stats_file, pipeline.counters().to_json());
  log->info("stopped cleanly");
  return 0;
}
