// DaemonConfig: fgmcald's configuration, from TOML (embedded default, or
// --config FILE) plus command-line overrides. See docs/CONFIG.md.
// Thread-safety: value type.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fgmcal/cal_math.h"
#include "fgmcal/status.h"

namespace fgmcal {

enum class OverflowPolicy : uint8_t {
  kBlock,       // never lose data: stop reading input, back-pressure through ZeroMQ
  kDropOldest,  // live quicklook: discard the oldest queued frame, counted
  kDropNewest,  // live quicklook: discard the incoming frame, counted
};
inline constexpr NameTable<OverflowPolicy, 3> kOverflowPolicyNames{{{{OverflowPolicy::kBlock, "block"},
                                                                     {OverflowPolicy::kDropOldest, "drop-oldest"},
                                                                     {OverflowPolicy::kDropNewest, "drop-newest"}}}};
inline const char* overflow_policy_name(OverflowPolicy p) {
  return kOverflowPolicyNames.name(p);
}
inline std::optional<OverflowPolicy> parse_overflow_policy(std::string_view s) {
  return kOverflowPolicyNames.parse(s);
}

struct DaemonConfig {
  // [input]
  std::string input_endpoint = "tcp://127.0.0.1:7600";
  bool input_bind = false;
  int input_hwm = 1000;
  double input_max_silence_s = 0.0;       // input.max_silence_s: /healthz 503 after this long without input (0 = off)
  std::vector<std::string> input_probes;  // topics to subscribe to (shards); empty = every probe
  // [output]
  std::string output_endpoint = "tcp://127.0.0.1:7601";
  bool output_bind = true;  // false: connect (e.g. to a proxy's XSUB)
  int output_hwm = 1000;
  bool output_nodrop = true;  // slow subscribers back-pressure instead of losing frames
  int output_linger_ms = 5000;
  bool output_dsl = false;                      // output.coordinates contains "dsl": despun frames on "dsl/<probe>"
  bool output_gse = false, output_gsm = false;  // ... "gse", "gsm": frames on "gse/<probe>", "gsm/<probe>"
  bool output_spin_fits = false;                // output.spin_fits: a SpinFit per spin on "fgs/<probe>"
  // [attitude]
  std::string attitude_file;  // attitude.file: time,spinras,spindec (needed by gse/gsm), hot-reloaded
  // [spin_model]
  std::string spin_model_file;          // spin_model.file: L1 state CDF(s), a file or a directory, hot-reloaded
  bool spin_model_every_frame = false;  // spin_model.source = "model" (else "frames": frames without a sun pulse)
  // [calibration]
  std::string cal_dir = "cal";
  CalOptions cal;              // calibration.profile, then filter_model / kr / dac_correction over it
  std::string dac_table;       // calibration.dac_table; empty = the built-in deploy/dac table
  std::string spin_harmonics;  // calibration.spin_harmonics: tables (file or directory); empty = off
  std::string shadows;         // calibration.shadows: start,stop intervals without the spin-harmonic removal
  int reload_poll_ms = 100;
  // [ring]
  size_t ring_slots = 64;
  size_t max_samples = 16384;  // per frame; larger frames are rejected as oversized
  OverflowPolicy policy = OverflowPolicy::kBlock;
  // [shutdown]
  double shutdown_timeout_s = 5.0;  // SIGTERM to exit, whatever the subscribers do
  // [log]
  std::string log_level = "info";
  double stats_interval_s = 10.0;
  std::string stats_file;  // JSON counters written every interval and at exit
  // [metrics]
  bool metrics_enabled = false;
  std::string metrics_address = "127.0.0.1";
  int metrics_port = 9464;
  // [security] CURVE (ZeroMQ's public-key encryption and authentication)
  bool curve_input = false;               // input socket is a CURVE server (bind) or client (connect)
  bool curve_output = false;              // output socket is a CURVE server
  std::string curve_key_file;             // this daemon's key pair (fgmcald keygen)
  std::string curve_allowed_subscribers;  // output's allow-list (security.allowed_subscribers, or allowed_clients)
  std::string curve_allowed_publishers;   // a bound CURVE input's allow-list (security.allowed_publishers)
  std::string curve_input_server_key;     // Z85 public key of the upstream server (input connect + curve)
  // Benchmark baseline only (--null-forwarder): the same sockets, decode,
  // validation, ring and encode, but bx,by,bz = raw counts, no calibration.
  bool null_forwarder = false;

  // Largest accepted ZeroMQ payload: the samples plus protobuf overhead.
  int64_t max_message_bytes() const { return static_cast<int64_t>(max_samples) * 3 * 4 + 4096; }
};

// The embedded default configuration (TOML text, documented in docs/CONFIG.md).
std::string_view default_config_toml();

// Every configuration key ("section.key"), in the one table the parser reads
// them from; docs/CONFIG.md and default_config_toml() document the same set
// (a test compares them).
std::vector<std::string_view> daemon_config_keys();

// Parses TOML text over `base`. Errors name `name`, the key and the problem;
// unknown keys are errors (a typo must not be silently ignored).
Result<DaemonConfig> parse_daemon_config(std::string_view toml_text, const std::string& name, DaemonConfig base = {});

// Where security.key_file is read from. An absolute path as given. A relative
// one is first a systemd credential (the unit's LoadCredential=: the file
// `credentials_dir`/key_file, when credentials_dir is set and that file is
// not the unit's SetCredential= fallback, the word "missing": no key
// installed), else relative to the directory of the config file
// `config_path` (or the working directory without one).
std::string resolve_key_file(const std::string& key_file, const char* credentials_dir, const std::string& config_path);

// Checks cross-field constraints (endpoints, sizes); error names the key.
Status validate_daemon_config(const DaemonConfig& c);

// The command line's settings, each left unset (empty, 0, false) unless given.
struct DaemonFlags {
  std::string config_path;  // --config: read over the embedded default
  std::string input, output, cal_dir, profile, filter_model, kr, dac, spin_tone, log_level, policy, stats_file;
  std::string metrics;  // ADDRESS:PORT
  bool input_bind = false, output_connect = false, null_forwarder = false;
  double stats_interval_s = 0;
  size_t ring_slots = 0, max_samples = 0;
  std::vector<std::string> probes;
};

// fgmcald's configuration: the embedded default, the file of --config over
// it, the flags over both (a flag wins over any file), the key file resolved
// (resolve_key_file with `credentials_dir`), then validated. A --profile
// replaces the calibration options as the profile key does (keeping
// averaging_mode); a profile's exact spin-tone removal is the live estimate
// here. Returns the error of the first bad place: file:line and key, or the
// flag and what it expects (names from their tables).
Result<DaemonConfig> load_daemon_config(const DaemonFlags& flags, const char* credentials_dir);

}  // namespace fgmcal
