// fgmcald's configuration as the daemon starts: the embedded default, the
// config file over it, the command line's flags over both (load_daemon_config).
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "details/config_rules.h"
#include "fgmcal/daemon_config.h"
#include "fgmcal/host_port.h"

namespace fgmcal {

using details::live_spin_tone_only;

namespace {

// A flag's name checked against its table (CLI11 checks it too; this unit
// does not rely on its caller for that).
template <typename E, size_t N>
Status flag_choice(const char* flag, const std::string& v, const NameTable<E, N>& names, E* out) {
  const auto e = names.parse(v);
  if (!e) return Status::invalid_argument(std::string(flag) + " '" + v + "' is not " + names.choices(", ", " or "));
  *out = *e;
  return Status::ok();
}

Status apply_flags(const DaemonFlags& f, DaemonConfig& c) {
  if (!f.input.empty()) c.input_endpoint = f.input;
  if (f.input_bind) c.input_bind = true;
  if (!f.output.empty()) c.output_endpoint = f.output;
  if (f.output_connect) c.output_bind = false;
  if (!f.cal_dir.empty()) c.cal_dir = f.cal_dir;
  if (!f.profile.empty()) {
    Profile p{};
    if (Status st = flag_choice("--profile", f.profile, kProfileNames, &p); !st.is_ok()) return st;
    const unsigned avg = c.cal.averaging_mode;
    c.cal = options_for_profile(p);
    c.cal.averaging_mode = avg;
  }
  bool on = false;
  if (!f.dac.empty()) {
    if (Status st = flag_choice("--dac-correction", f.dac, kSwitchNames, &on); !st.is_ok()) return st;
    c.cal.dac_correction = on;
  }
  if (!f.spin_tone.empty()) {
    if (Status st = flag_choice("--spin-tone", f.spin_tone, kSwitchNames, &on); !st.is_ok()) return st;
    c.cal.spin_tone = on ? SpinToneMode::kLive : SpinToneMode::kOff;
  }
  if (!f.filter_model.empty()) {
    if (Status st = flag_choice("--filter-model", f.filter_model, kFilterModelNames, &c.cal.filter_model); !st.is_ok())
      return st;
  }
  if (!f.kr.empty()) {
    if (Status st = flag_choice("--kr", f.kr, kKrModeNames, &c.cal.kr_mode); !st.is_ok()) return st;
  }
  if (!f.policy.empty()) {
    if (Status st = flag_choice("--policy", f.policy, kOverflowPolicyNames, &c.policy); !st.is_ok()) return st;
  }
  if (!f.log_level.empty()) c.log_level = f.log_level;  // validated with the file's value
  if (!f.stats_file.empty()) c.stats_file = f.stats_file;
  if (f.stats_interval_s > 0) c.stats_interval_s = f.stats_interval_s;
  if (f.ring_slots) c.ring_slots = f.ring_slots;
  if (f.max_samples) c.max_samples = f.max_samples;
  if (f.null_forwarder) c.null_forwarder = true;
  if (!f.probes.empty()) c.input_probes = f.probes;
  if (!f.metrics.empty()) {
    if (!parse_host_port(f.metrics, &c.metrics_address, &c.metrics_port)) {
      return Status::invalid_argument("--metrics '" + f.metrics + "': expected ADDRESS:PORT");
    }
    c.metrics_enabled = true;
  }
  live_spin_tone_only(c);
  return Status::ok();
}

}  // namespace

Result<DaemonConfig> load_daemon_config(const DaemonFlags& flags, const char* credentials_dir) {
  auto cfg = parse_daemon_config(default_config_toml(), "<embedded default>");
  if (cfg.is_ok() && !flags.config_path.empty()) {
    std::ifstream f(flags.config_path);
    if (!f) return Status::io_error(flags.config_path + ": cannot open (" + std::strerror(errno) + ")");
    std::stringstream ss;
    ss << f.rdbuf();
    cfg = parse_daemon_config(ss.str(), flags.config_path, cfg.value());
  }
  if (!cfg.is_ok()) return cfg.status();
  DaemonConfig c = std::move(cfg.value());
  c.curve_key_file = resolve_key_file(c.curve_key_file, credentials_dir, flags.config_path);
  if (Status st = apply_flags(flags, c); !st.is_ok()) return st;
  if (Status st = validate_daemon_config(c); !st.is_ok()) return st;
  return c;
}

}  // namespace fgmcal
