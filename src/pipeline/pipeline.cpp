// Pipeline: owns the sockets' context, the Handoff between the Receiver
// (receiver.cpp) and the Worker (worker.cpp), the reload watcher and the threads.
#include "fgmcal/pipeline.h"

#include <pthread.h>
#include <spdlog/spdlog.h>

#include <exception>
#include <system_error>

#include "cal_registry.h"
#include "details/products_in_service.h"
#include "fgmcal/attitude_file.h"
#include "fgmcal/curve_auth.h"
#include "fgmcal/dac_correction.h"
#include "fgmcal/reload_watcher.h"
#include "fgmcal/zmq_transport.h"
#include "receiver.h"
#include "worker.h"

namespace fgmcal {

struct Pipeline::Impl {
  Impl(Pipeline& p, std::shared_ptr<spdlog::logger> l, DacTable table)
      : log(std::move(l)),
        dac_table(std::move(table)),
        handoff(p.cfg_.ring_slots, p.cfg_.max_samples),
        receiver(p.cfg_, p.counters_, handoff, log),
        worker(p.cfg_, p.counters_, handoff, registry, attitude, harmonics, spin_models, dac_table, log),
        // The stability window is one poll period (calibration.reload_poll_ms), for every file.
        watcher(p.cfg_.reload_poll_ms, std::chrono::milliseconds(p.cfg_.reload_poll_ms)) {}

  // Every watched file of the daemon on the one watcher (one thread): the cal
  // files, then attitude.file, calibration.spin_harmonics, spin_model.file.
  // Returns the error that stops start-up (a table set or a spin model asked
  // for that cannot be read: the output would not be the one asked for).
  Status watch_files(const DaemonConfig& cfg, DaemonCounters& counters, size_t* cal_loaded) {
    CalWatchOptions opts;
    opts.bz_drift_probe_e_only = cfg.cal.bz_drift_probe_e_only;
    *cal_loaded = watch_cal_files(
        watcher, cfg.cal_dir, registry, counters,
        [this](bool err, const std::string& m) {
          if (err)
            log->error("cal: {}", m);
          else
            log->info("cal: {}", m);
        },
        opts);
    // A missing or bad attitude file is logged; frames get no GSE/GSM until one loads.
    if (!cfg.attitude_file.empty()) (void)watch_attitude(cfg, counters);
    if (!cfg.spin_harmonics.empty() && !watch_harmonics(cfg, counters))
      return Status::invalid_argument("calibration.spin_harmonics: the tables cannot be read (see the log)");
    if (!cfg.spin_model_file.empty() && !watch_spin_model(cfg, counters))
      return Status::invalid_argument("spin_model.file: the spin model cannot be read (see the log)");
    watcher.start();
    return Status::ok();
  }

  // spin_model.file, every state file read at once so the worker does no I/O;
  // re-read on change: a bad file keeps the previous model.
  bool watch_spin_model(const DaemonConfig& cfg, DaemonCounters& counters) {
    const std::string path = cfg.spin_model_file;
    auto load = [this, path, &counters, version = uint64_t{0}]() mutable -> Result<std::string> {
      auto m = load_spin_models({path}, SpinModelOptions{});
      if (!m.is_ok()) return m.status();
      std::string probes;
      for (size_t p = 0; p < kNumProbes; ++p)
        if (m.value()[p]) probes += std::string(probes.empty() ? "" : ",") + kProbeNames[p];
      spin_models.set(std::make_shared<const SpinModels>(std::move(m.value())));
      counters.spin_model_version.store(++version, std::memory_order_relaxed);
      return path + ": spin model version " + std::to_string(version) + " in service for " + probes;
    };
    auto report = counted("spin model", counters.spin_model_reloads_ok, counters.spin_model_reloads_failed,
                          [this] { return spin_models.get() != nullptr; });
    return watcher.add(path, load, report);
  }

  // The one reporting rule of the watched files beside the cal files: a
  // reload (the first load is not one) counted in `ok` or `failed`, each
  // logged; a failed one leaves the version in service (CONFIG.md).
  ReloadWatcher::Report counted(const char* what, DaemonCounters::C& ok, DaemonCounters::C& failed,
                                std::function<bool()> in_service) {
    return [this, what, &ok, &failed, in_service](bool good, bool initial, const std::string& m) {
      if (!initial) (good ? ok : failed).fetch_add(1, std::memory_order_relaxed);
      if (good) {
        log->info("{}: {}", what, m);
        return;
      }
      log->error("{}: {}; {}", what, m, in_service() ? "keeping the version in service" : "none in service");
    };
  }

  // attitude.file, re-read on change: a bad file keeps the previous one.
  bool watch_attitude(const DaemonConfig& cfg, DaemonCounters& counters) {
    const std::string path = cfg.attitude_file;
    auto load = [this, path, &counters, version = uint64_t{0}]() mutable -> Result<std::string> {
      auto a = load_attitude_file(path);
      if (!a.is_ok()) return a.status();
      const size_t rows = a.value().size();
      attitude.set(std::make_shared<const Attitude>(std::move(a.value())));
      counters.attitude_version.store(++version, std::memory_order_relaxed);
      return path + ": attitude version " + std::to_string(version) + " in service, " + std::to_string(rows) + " rows";
    };
    auto report = counted("attitude", counters.attitude_reloads_ok, counters.attitude_reloads_failed,
                          [this] { return attitude.get() != nullptr; });
    return watcher.add(path, load, report);
  }

  // calibration.spin_harmonics (and .shadows), every table read at once so the
  // worker does no I/O; re-read on change: a bad table keeps the previous set.
  bool watch_harmonics(const DaemonConfig& cfg, DaemonCounters& counters) {
    const std::string path = cfg.spin_harmonics, shadows = cfg.shadows;
    auto load = [this, path, shadows, &counters, version = uint64_t{0}]() mutable -> Result<std::string> {
      auto h = std::make_shared<details::HarmonicsInService>(path);
      if (Status st = h->source.preload(); !st.is_ok()) return st;
      if (!shadows.empty()) {
        auto sh = load_shadow_intervals(shadows);
        if (!sh.is_ok()) return sh.status();
        h->shadows = std::move(sh.value());
      }
      harmonics.set(std::move(h));
      counters.harmonics_version.store(++version, std::memory_order_relaxed);
      return path + ": spin-harmonic tables version " + std::to_string(version) + " in service";
    };
    auto report = counted("spin harmonics", counters.harmonics_reloads_ok, counters.harmonics_reloads_failed,
                          [this] { return harmonics.get() != nullptr; });
    return watcher.add(path, load, report);
  }

  // A thread body that lets no exception out: it is logged, and the
  // pipeline stops as if asked (the receiver's stop ends the worker too).
  template <typename Fn>
  void guarded(const char* name, Fn fn) {
    try {
      fn();
      return;
    } catch (const std::exception& e) {
      log->critical("{} thread: {}; stopping", name, e.what());
    } catch (...) {
      log->critical("{} thread: unknown exception; stopping", name);
    }
    receiver.request_stop();
    handoff.input_done.store(true, std::memory_order_release);
    handoff.frame_ready.ring();
  }

  // With CURVE on either socket: loads the key pair into *keys and, for each
  // CURVE server socket, starts the ZAP handler on its allow-list (one
  // domain per socket: the right to subscribe is not the right to publish).
  Status start_security(const DaemonConfig& cfg, DaemonCounters& counters, CurveKeyPair* keys) {
    if (!cfg.curve_input && !cfg.curve_output) return Status::ok();
    auto k = load_curve_keypair(cfg.curve_key_file);
    if (!k.is_ok()) return k.status();
    *keys = k.value();
    if (cfg.curve_output && cfg.curve_allowed_subscribers.empty()) {
      return Status::invalid_argument(
          "security.allowed_subscribers (or allowed_clients) is required with curve_output");
    }
    if (cfg.curve_input && cfg.input_bind && cfg.curve_allowed_publishers.empty()) {
      return Status::invalid_argument("security.allowed_publishers is required for a bound CURVE input");
    }
    std::vector<ZapHandler::Domain> lists;
    if (cfg.curve_output) lists.push_back({kZapDomainOutput, cfg.curve_allowed_subscribers});
    if (cfg.curve_input && cfg.input_bind) lists.push_back({kZapDomainInput, cfg.curve_allowed_publishers});
    if (lists.empty()) return Status::ok();
    auto zap_log = log;
    zap = std::make_unique<ZapHandler>(ctx, std::move(lists),
                                       ZapHandler::Counters{counters.auth_denied, counters.auth_list_errors},
                                       [zap_log](const std::string& m) { zap_log->warn("security: {}", m); });
    return zap->start();
  }

  // The two threads, named (15 characters at most) so an operator's `top -H`
  // or /proc/PID/task/*/comm tells them apart.
  Status start_threads() {
    try {
      worker_thread = std::thread([this] {
        pthread_setname_np(pthread_self(), "fgmcald-worker");
        guarded("worker", [this] { worker.run(); });
      });
      rx_thread = std::thread([this] {
        pthread_setname_np(pthread_self(), "fgmcald-recv");
        guarded("receiver", [this] { receiver.run(); });
      });
    } catch (const std::system_error& e) {  // no thread to be had: the worker, if started, is stopped
      receiver.request_stop();
      handoff.input_done.store(true, std::memory_order_release);
      handoff.frame_ready.ring();
      if (worker_thread.joinable()) worker_thread.join();
      return Status::unavailable(std::string("cannot start the pipeline's threads: ") + e.what());
    }
    return Status::ok();
  }

  std::shared_ptr<spdlog::logger> log;
  zmq::context_t ctx{1};
  std::unique_ptr<ZapHandler> zap;  // declared after ctx: stopped before the context closes
  // Read by the worker, written by the watcher; both outlive neither.
  CalRegistry registry;
  details::AttitudeRegistry attitude;
  details::HarmonicsRegistry harmonics;
  details::SpinModelRegistry spin_models;
  const DacTable dac_table;  // read-only once the threads start
  details::Handoff handoff;
  details::Receiver receiver;
  details::Worker worker;
  ReloadWatcher watcher;  // every watched file (watch_files); declared after what its loads write
  std::thread rx_thread, worker_thread;
};

Pipeline::Pipeline(DaemonConfig cfg) : cfg_(std::move(cfg)) {}

Pipeline::~Pipeline() {
  if (impl_) {
    request_stop();
    wait();
  }
}

Status Pipeline::start() {
  auto log = spdlog::get("fgmcald");
  if (!log) log = spdlog::default_logger();
  DacTable dac_table = DacTable::builtin();
  if (!cfg_.dac_table.empty()) {
    auto t = DacTable::load(cfg_.dac_table);
    if (!t.is_ok()) return Status::invalid_argument("calibration.dac_table: " + t.status().message());
    dac_table = t.value();
  }
  impl_ = std::make_unique<Impl>(*this, log, std::move(dac_table));
  counters_.started_ns.store(static_cast<uint64_t>(details::Clock::now().time_since_epoch().count()),
                             std::memory_order_relaxed);
  CurveKeyPair keys;
  if (Status st = impl_->start_security(cfg_, counters_, &keys); !st.is_ok()) return st;
  transport::SocketOptions in;
  if (cfg_.curve_input) {
    in.curve_public = keys.public_key;
    in.curve_secret = keys.secret_key;
    if (!cfg_.input_bind) in.curve_server_key = cfg_.curve_input_server_key;
    in.zap_domain = kZapDomainInput;
  }
  in.hwm = cfg_.input_hwm;
  in.bind = cfg_.input_bind;
  in.max_message_bytes = cfg_.max_message_bytes() * 2;
  if (!cfg_.input_probes.empty())
    in.subscribe =
        cfg_.input_probes;  // a shard: its probes' topics only  // ZeroMQ drops the peer above this; we count the rest
  // The socket factories: used at start and again when an allow-list loses
  // a key (ZAP runs at the handshake only, so a revoked key's open
  // connection is cut by replacing its socket; the others reconnect).
  auto make_input = [this, in, n = 0]() mutable -> Result<details::SocketPair> {
    auto sub = transport::make_socket(impl_->ctx, zmq::socket_type::sub, cfg_.input_endpoint, in);
    if (!sub.is_ok()) return Status::unavailable("input " + sub.status().message());
    zmq::socket_t monitor =
        transport::monitor_socket(impl_->ctx, sub.value(), "inproc://fgmcald.input.monitor." + std::to_string(n++),
                                  ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_CONNECTED | ZMQ_EVENT_CONNECT_DELAYED |
                                      ZMQ_EVENT_CONNECT_RETRIED | transport::kHandshakeFailedEvents);
    return std::make_pair(std::move(sub.value()), std::move(monitor));
  };
  auto input = make_input();
  if (!input.is_ok()) return input.status();
  transport::SocketOptions out;
  if (cfg_.curve_output) {
    out.curve_public = keys.public_key;
    out.curve_secret = keys.secret_key;
    out.zap_domain = kZapDomainOutput;
  }
  out.hwm = cfg_.output_hwm;
  out.bind = cfg_.output_bind;
  out.nodrop = cfg_.output_nodrop;
  out.linger_ms = cfg_.output_linger_ms;
  // The output's monitor reports the handshakes that fail before ZAP is asked
  // (a plain client, a wrong server key): counted, not silent.
  auto make_output = [this, out, n = 0]() mutable -> Result<details::SocketPair> {
    auto pub = transport::make_socket(impl_->ctx, zmq::socket_type::pub, cfg_.output_endpoint, out);
    if (!pub.is_ok()) return Status::unavailable("output " + pub.status().message());
    zmq::socket_t monitor =
        transport::monitor_socket(impl_->ctx, pub.value(), "inproc://fgmcald.output.monitor." + std::to_string(n++),
                                  transport::kHandshakeFailedEvents);
    return std::make_pair(std::move(pub.value()), std::move(monitor));
  };
  auto pub = make_output();
  if (!pub.is_ok()) return pub.status();
  impl_->receiver.attach(std::move(input.value().first), std::move(input.value().second));
  impl_->worker.attach(std::move(pub.value().first), std::move(pub.value().second));
  if (impl_->zap) {
    if (const auto* g = impl_->zap->revocations(kZapDomainInput)) impl_->receiver.on_revocation(g, make_input);
    if (const auto* g = impl_->zap->revocations(kZapDomainOutput)) impl_->worker.on_revocation(g, make_output);
  }
  if (Status st = impl_->watch_files(cfg_, counters_, &cal_loaded_); !st.is_ok()) return st;
  return impl_->start_threads();
}

void Pipeline::request_stop() {
  if (!impl_) return;
  // Leave a little of the budget for closing the sockets and the final stats.
  const auto budget = std::chrono::duration<double>(cfg_.shutdown_timeout_s * 0.9);
  impl_->worker.set_deadline(details::Clock::now() + std::chrono::duration_cast<details::Clock::duration>(budget));
  impl_->receiver.request_stop();
}

void Pipeline::wait() {
  if (!impl_) return;
  if (impl_->rx_thread.joinable()) impl_->rx_thread.join();
  if (impl_->worker_thread.joinable()) impl_->worker_thread.join();
  impl_->watcher.stop();
  impl_->receiver.close();
  impl_->worker.close();  // linger flushes queued frames to subscribers
  if (impl_->zap) impl_->zap->stop();
  impl_->ctx.close();
}

}  // namespace fgmcal
