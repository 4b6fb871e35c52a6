#include "fgmcal/daemon_config.h"

#include <toml++/toml.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "details/config_rules.h"
#include "fgmcal/frame_calibrator.h"
#include "fgmcal/host_port.h"
#include "fgmcal/probe.h"
#include "fgmcal/zmq_transport.h"

namespace fgmcal {

std::string_view default_config_toml() {
  return R"(# fgmcald embedded default configuration: runs out of the box on loopback.
[input]
endpoint = "tcp://127.0.0.1:7600"   # raw RawFrame feed (SUB)
bind = false                        # connect (default) or bind
hwm = 1000                          # receive high-water mark, messages
probes = []                         # subscribe to these probes only (a shard), e.g. ["tha", "thb"]; [] = all
max_silence_s = 0                   # /healthz says 503 (and /metrics shows) after this long without input; 0 = off

[output]
endpoint = "tcp://127.0.0.1:7601"   # SslFrame publisher (PUB)
bind = true                         # false: connect, e.g. to a proxy's XSUB (scale-out)
hwm = 1000
nodrop = true                       # a slow subscriber back-pressures instead of losing frames
linger_ms = 5000                    # time to flush queued frames at shutdown
coordinates = ["ssl"]               # add "dsl", "gse", "gsm": frames on "dsl/<probe>", "gse/<probe>", "gsm/<probe>"
                                    # (need sun_pulse_time; gse and gsm need attitude.file)
spin_fits = false                   # a SpinFit message per completed spin on "fgs/<probe>" (needs sun_pulse_time)

[attitude]
file = ""                           # spin-axis attitude CSV time,spinras,spindec (GEI of date, degrees); re-read on change

[spin_model]
file = ""                           # L1 state CDF(s) th?_l1_state_*.cdf, a file or a directory: the mission's spin model; re-read on change
source = "frames"                   # frames: it serves frames without a sun pulse | model: every frame (replayed archive L1)

[calibration]
cal_dir = "cal"                     # holds tha_fgmcal.txt .. the_fgmcal.txt
profile = "seed"                    # seed (the document) | spedas (the mission's default processing)
# filter_model = "seed"             # seed | seed-calmd | spedas | none; overrides the profile's
# kr = "header"                     # header | fixed; overrides the profile's
# dac_correction = false            # DAC non-linearity correction; overrides the profile's (spedas: true)
# spin_tone = false                 # live spin-tone estimate subtracted from x, y; overrides the profile's (spedas: true)
dac_table = ""                      # DAC tables file; "" = built in (deploy/dac/thm_fgm_dac_corrections.txt)
spin_harmonics = ""                 # spin-harmonic tables: one file, or the mission's monthly files' directory; "" = off
shadows = ""                        # start,stop intervals (unix s) left without the spin-harmonic removal
averaging_mode = 2                  # header filter mode of on-board averaged data
reload_poll_ms = 100                # watched files: poll period and stability window

[ring]
slots = 64                          # frames queued between receiver and worker
max_samples = 16384                 # per frame; larger frames are rejected (oversized)
policy = "block"                    # block | drop-oldest | drop-newest

[shutdown]
timeout_s = 5                       # SIGTERM/SIGINT: stop reading at once, publish what the ring holds,
                                    # exit within this many seconds (undeliverable frames are counted)

[metrics]
enabled = false                     # Prometheus /metrics and /healthz over HTTP
address = "127.0.0.1"               # loopback unless a remote scraper needs it
port = 9464

[security]
curve_input = false                 # CURVE on the input socket
curve_output = false                # CURVE on the output socket (subscribers need an allowed key)
key_file = ""                       # this daemon's key pair, from `fgmcald keygen`; relative: a systemd credential, else next to this file
allowed_subscribers = ""            # output: file of subscriber public keys (Z85, one a line); re-read on change
allowed_publishers = ""             # a bound CURVE input: file of publisher public keys (a subscriber's key cannot publish)
# allowed_clients = ""              # the old name of allowed_subscribers
input_server_key = ""               # upstream server's public key when the input connects with CURVE

[log]
level = "info"                      # trace | debug | info | warn | error
stats_interval_s = 10               # periodic one-line counters
stats_file = ""                     # JSON counters, rewritten every interval and at exit
)";
}

namespace {

// One row per configuration key: its name and how it is read into the
// config. The unknown-key check, the reading, daemon_config_keys() (which
// tests compare with docs/CONFIG.md and the embedded default) all come from
// this table, so a key is declared once.
using ReadFn = Status (*)(const toml::node&, const std::string& where, DaemonConfig&);
struct Key {
  const char* name;
  ReadFn read;
};

Status wrong_type(const std::string& where) {
  return Status::invalid_argument(where + " has the wrong type");
}

template <typename T>
Status get(const toml::node& n, const std::string& where, T* out) {
  auto v = n.value<T>();
  if (!v) return wrong_type(where);
  *out = *v;
  return Status::ok();
}

// An integer key within [lo, hi], stored in a member of another integer type.
template <int64_t kLo, int64_t kHi, typename M>
Status get_int(const toml::node& n, const std::string& where, M* out) {
  int64_t v = 0;
  if (Status st = get(n, where, &v); !st.is_ok()) return st;
  if (v < kLo || v > kHi) {
    return Status::invalid_argument(where + " = " + std::to_string(v) + " is outside " + std::to_string(kLo) + ".." +
                                    std::to_string(kHi));
  }
  *out = static_cast<M>(v);
  return Status::ok();
}

// A string key naming one value of an enum, one of `names`.
template <typename E, size_t N>
Status get_choice(const toml::node& n, const std::string& where, const NameTable<E, N>& names, E* out) {
  std::string v;
  if (Status st = get(n, where, &v); !st.is_ok()) return st;
  const auto e = names.parse(v);
  if (!e) return Status::invalid_argument(where + " '" + v + "' is not " + names.choices(", ", " or "));
  *out = *e;
  return Status::ok();
}

#define FGMCAL_KEY(key, expr)                                                                      \
  Key {                                                                                            \
    key, [](const toml::node& n, const std::string& w, DaemonConfig& c) -> Status { return expr; } \
  }

const Key kKeys[] = {
    // The profile first: it resets every calibration option it sets, and the
    // single calibration keys of the same text then override it (docs/CONFIG.md).
    Key{"calibration.profile",
        [](const toml::node& n, const std::string& w, DaemonConfig& c) -> Status {
          Profile p = Profile::kSeed;
          if (Status st = get_choice(n, w, kProfileNames, &p); !st.is_ok()) return st;
          const unsigned avg_keep = c.cal.averaging_mode;
          c.cal = options_for_profile(p);
          c.cal.averaging_mode = avg_keep;
          return Status::ok();
        }},
    FGMCAL_KEY("input.endpoint", get(n, w, &c.input_endpoint)),
    FGMCAL_KEY("input.bind", get(n, w, &c.input_bind)),
    FGMCAL_KEY("input.hwm", (get_int<1, 10000000>(n, w, &c.input_hwm))),
    FGMCAL_KEY("input.max_silence_s", get(n, w, &c.input_max_silence_s)),
    Key{"input.probes",
        [](const toml::node& n, const std::string& w, DaemonConfig& c) -> Status {
          const toml::array* a = n.as_array();
          if (!a) return Status::invalid_argument(w + " must be an array of probe names");
          c.input_probes.clear();
          for (const auto& e : *a) {
            const std::string v = e.value_or(std::string());
            if (probe_index(v) < 0) return Status::invalid_argument(w + ": '" + v + "' is not tha..the");
            c.input_probes.push_back(v);
          }
          return Status::ok();
        }},
    FGMCAL_KEY("output.endpoint", get(n, w, &c.output_endpoint)),
    FGMCAL_KEY("output.bind", get(n, w, &c.output_bind)),
    FGMCAL_KEY("output.hwm", (get_int<1, 10000000>(n, w, &c.output_hwm))),
    FGMCAL_KEY("output.nodrop", get(n, w, &c.output_nodrop)),
    FGMCAL_KEY("output.linger_ms", (get_int<0, 600000>(n, w, &c.output_linger_ms))),
    Key{"output.coordinates",
        [](const toml::node& n, const std::string& w, DaemonConfig& c) -> Status {
          const toml::array* a = n.as_array();
          if (!a) return Status::invalid_argument(w + " must be an array of \"ssl\", \"dsl\", \"gse\", \"gsm\"");
          c.output_dsl = c.output_gse = c.output_gsm = false;
          bool ssl = false;
          for (const auto& e : *a) {
            const std::string v = e.value_or(std::string());
            bool* flag = v == "ssl" ? &ssl : v == "dsl" ? &c.output_dsl : v == "gse" ? &c.output_gse
                                                      : v == "gsm" ? &c.output_gsm : nullptr;
            if (!flag) return Status::invalid_argument(w + ": '" + v + "' is not ssl, dsl, gse or gsm");
            *flag = true;
          }
          if (!ssl) return Status::invalid_argument(w + " must contain \"ssl\" (the others are derived from it)");
          return Status::ok();
        }},
    FGMCAL_KEY("output.spin_fits", get(n, w, &c.output_spin_fits)),
    FGMCAL_KEY("attitude.file", get(n, w, &c.attitude_file)),
    FGMCAL_KEY("spin_model.file", get(n, w, &c.spin_model_file)),
    Key{"spin_model.source",
        [](const toml::node& n, const std::string& w, DaemonConfig& c) -> Status {
          SpinModelSource src = SpinModelSource::kFrames;
          if (Status st = get_choice(n, w, kSpinModelSourceNames, &src); !st.is_ok()) return st;
          c.spin_model_every_frame = src == SpinModelSource::kModel;
          return Status::ok();
        }},
    FGMCAL_KEY("calibration.cal_dir", get(n, w, &c.cal_dir)),
    FGMCAL_KEY("calibration.filter_model", get_choice(n, w, kFilterModelNames, &c.cal.filter_model)),
    FGMCAL_KEY("calibration.kr", get_choice(n, w, kKrModeNames, &c.cal.kr_mode)),
    FGMCAL_KEY("calibration.dac_correction", get(n, w, &c.cal.dac_correction)),
    FGMCAL_KEY("calibration.dac_table", get(n, w, &c.dac_table)),
    FGMCAL_KEY("calibration.spin_harmonics", get(n, w, &c.spin_harmonics)),
    FGMCAL_KEY("calibration.shadows", get(n, w, &c.shadows)),
    Key{"calibration.spin_tone",
        [](const toml::node& n, const std::string& w, DaemonConfig& c) -> Status {
          bool on = false;
          if (Status st = get(n, w, &on); !st.is_ok()) return st;
          c.cal.spin_tone = on ? SpinToneMode::kLive : SpinToneMode::kOff;
          return Status::ok();
        }},
    FGMCAL_KEY("calibration.averaging_mode", (get_int<0, 3>(n, w, &c.cal.averaging_mode))),
    FGMCAL_KEY("calibration.reload_poll_ms", (get_int<10, 10000>(n, w, &c.reload_poll_ms))),
    FGMCAL_KEY("ring.slots", (get_int<1, 65536>(n, w, &c.ring_slots))),
    FGMCAL_KEY("ring.max_samples", (get_int<1, (1 << 22)>(n, w, &c.max_samples))),
    FGMCAL_KEY("ring.policy", get_choice(n, w, kOverflowPolicyNames, &c.policy)),
    FGMCAL_KEY("shutdown.timeout_s", get(n, w, &c.shutdown_timeout_s)),
    FGMCAL_KEY("metrics.enabled", get(n, w, &c.metrics_enabled)),
    FGMCAL_KEY("metrics.address", get(n, w, &c.metrics_address)),
    FGMCAL_KEY("metrics.port", (get_int<0, 65535>(n, w, &c.metrics_port))),
    FGMCAL_KEY("security.curve_input", get(n, w, &c.curve_input)),
    FGMCAL_KEY("security.curve_output", get(n, w, &c.curve_output)),
    FGMCAL_KEY("security.key_file", get(n, w, &c.curve_key_file)),
    // The old name first, so the new one wins when both are given.
    FGMCAL_KEY("security.allowed_clients", get(n, w, &c.curve_allowed_subscribers)),
    FGMCAL_KEY("security.allowed_subscribers", get(n, w, &c.curve_allowed_subscribers)),
    FGMCAL_KEY("security.allowed_publishers", get(n, w, &c.curve_allowed_publishers)),
    FGMCAL_KEY("security.input_server_key", get(n, w, &c.curve_input_server_key)),
    FGMCAL_KEY("log.level", get(n, w, &c.log_level)),
    FGMCAL_KEY("log.stats_interval_s", get(n, w, &c.stats_interval_s)),
    FGMCAL_KEY("log.stats_file", get(n, w, &c.stats_file)),
};
#undef FGMCAL_KEY

}  // namespace

std::vector<std::string_view> daemon_config_keys() {
  std::vector<std::string_view> out;
  for (const Key& k : kKeys) out.emplace_back(k.name);
  return out;
}

Result<DaemonConfig> parse_daemon_config(std::string_view text, const std::string& name, DaemonConfig c) {
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    return Status::parse_error(name + ":" + std::to_string(e.source().begin.line) + ": " +
                               std::string(e.description()));
  }
  for (const auto& [sec, node] : root) {
    const toml::table* t = node.as_table();
    if (!t) return Status::invalid_argument(name + ": top-level key '" + std::string(sec.str()) + "' is not a section");
    for (const auto& [key, v] : *t) {
      (void)v;
      const std::string full = std::string(sec.str()) + "." + std::string(key.str());
      bool known = false;
      for (const Key& k : kKeys) known = known || full == k.name;
      if (!known) return Status::invalid_argument(name + ": unknown key '" + full + "'");
    }
  }
  for (const Key& k : kKeys) {
    const toml::node* n = root.at_path(k.name).node();
    if (!n) continue;
    if (Status st = k.read(*n, name + ": " + k.name, c); !st.is_ok()) return st;
  }
  details::live_spin_tone_only(c);
  return c;
}

Status validate_daemon_config(const DaemonConfig& c) {
  if (!transport::valid_endpoint(c.input_endpoint)) {
    return Status::invalid_argument("input.endpoint '" + c.input_endpoint + "' is not tcp://, ipc:// or inproc://");
  }
  if (!transport::valid_endpoint(c.output_endpoint)) {
    return Status::invalid_argument("output.endpoint '" + c.output_endpoint + "' is not tcp://, ipc:// or inproc://");
  }
  if (c.cal_dir.empty()) return Status::invalid_argument("calibration.cal_dir is empty");
  if (c.spin_model_every_frame && c.spin_model_file.empty())
    return Status::invalid_argument("spin_model.source \"model\" needs spin_model.file (L1 state CDFs)");
  if ((c.output_gse || c.output_gsm) && c.attitude_file.empty()) {
    return Status::invalid_argument("output.coordinates \"gse\"/\"gsm\" needs attitude.file (time,spinras,spindec)");
  }
  if (!kLogLevelNames.parse(c.log_level))
    return Status::invalid_argument("log.level '" + c.log_level + "' is not " + kLogLevelNames.choices(", ", " or "));
  if (!(c.stats_interval_s > 0)) return Status::invalid_argument("log.stats_interval_s must be > 0");
  if (!(c.input_max_silence_s >= 0) || c.input_max_silence_s > 86400 * 365.0) {
    return Status::invalid_argument("input.max_silence_s must be >= 0 seconds (0 = off)");
  }
  if (!(c.shutdown_timeout_s > 0) || c.shutdown_timeout_s > 3600) {
    return Status::invalid_argument("shutdown.timeout_s must be > 0 and <= 3600 seconds");
  }
  if ((c.curve_input || c.curve_output) && c.curve_key_file.empty()) {
    return Status::invalid_argument("security.key_file is required with curve_input/curve_output (fgmcald keygen)");
  }
  if (c.curve_output && c.curve_allowed_subscribers.empty()) {
    return Status::invalid_argument("security.allowed_subscribers (or allowed_clients) is required with curve_output");
  }
  if (c.curve_input && c.input_bind && c.curve_allowed_publishers.empty()) {
    return Status::invalid_argument(
        "security.allowed_publishers is required for a bound CURVE input (the subscribers' list does not grant "
        "publishing)");
  }
  if (c.curve_input && !c.input_bind && c.curve_input_server_key.size() != 40) {
    return Status::invalid_argument(
        "security.input_server_key (40 Z85 characters) is required when the input connects with CURVE");
  }
  return Status::ok();
}

std::string resolve_key_file(const std::string& key_file, const char* credentials_dir, const std::string& config_path) {
  if (key_file.empty() || key_file.front() == '/') return key_file;
  if (credentials_dir && *credentials_dir) {
    const std::string cred = std::string(credentials_dir) + "/" + key_file;
    std::ifstream f(cred);
    std::string first;
    if (f && std::getline(f, first) && first != "missing") return cred;
  }
  const size_t slash = config_path.find_last_of('/');
  if (slash == std::string::npos) return key_file;
  return config_path.substr(0, slash + 1) + key_file;
}

}  // namespace fgmcal
