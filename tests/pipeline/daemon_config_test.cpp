#include "fgmcal/daemon_config.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <set>
#include <sstream>

namespace fgmcal {
namespace {

TEST(DaemonConfig, EmbeddedDefaultParsesToTheDocumentedDefaults) {
  auto c = parse_daemon_config(default_config_toml(), "<default>");
  ASSERT_TRUE(c.is_ok()) << c.status().message();
  EXPECT_EQ(c.value().input_endpoint, "tcp://127.0.0.1:7600");
  EXPECT_FALSE(c.value().input_bind);
  EXPECT_EQ(c.value().output_endpoint, "tcp://127.0.0.1:7601");
  EXPECT_EQ(c.value().policy, OverflowPolicy::kBlock);
  EXPECT_EQ(c.value().cal.filter_model, FilterModel::kSeed);
  EXPECT_EQ(c.value().cal.kr_mode, KrMode::kHeader);
  EXPECT_EQ(c.value().cal.averaging_mode, 2u);
  EXPECT_EQ(c.value().ring_slots, 64u);
  EXPECT_TRUE(validate_daemon_config(c.value()).is_ok());
}

TEST(DaemonConfig, OverridesAndErrorsNameTheKey) {
  auto c =
      parse_daemon_config("[ring]\npolicy = \"drop-oldest\"\nslots = 8\n[calibration]\nkr = \"fixed\"\n", "x.toml");
  ASSERT_TRUE(c.is_ok());
  EXPECT_EQ(c.value().policy, OverflowPolicy::kDropOldest);
  EXPECT_EQ(c.value().ring_slots, 8u);
  EXPECT_EQ(c.value().cal.kr_mode, KrMode::kFixed);
  EXPECT_EQ(parse_daemon_config("[ring]\npolicy = \"maybe\"\n", "x.toml").status().message(),
            "x.toml: ring.policy 'maybe' is not block, drop-oldest or drop-newest");
  EXPECT_EQ(parse_daemon_config("[ring]\nslots = \"4\"\n", "x.toml").status().message(),
            "x.toml: ring.slots has the wrong type");
  EXPECT_EQ(parse_daemon_config("[input]\nendpont = \"x\"\n", "x.toml").status().message(),
            "x.toml: unknown key 'input.endpont'");
  EXPECT_EQ(parse_daemon_config("[calibration]\naveraging_mode = 7\n", "x.toml").status().message(),
            "x.toml: calibration.averaging_mode = 7 is outside 0..3");
  EXPECT_EQ(parse_daemon_config("[calibration]\nfilter_model = \"best\"\n", "x.toml").status().message(),
            "x.toml: calibration.filter_model 'best' is not seed, seed-calmd, spedas or none");
  EXPECT_EQ(parse_daemon_config("x = 1\n", "x.toml").status().message(), "x.toml: top-level key 'x' is not a section");
  EXPECT_EQ(parse_daemon_config("[ring\n", "x.toml").status().message().rfind("x.toml:1: ", 0), 0u);
  DaemonConfig d;
  d.output_endpoint = "udp://x";
  EXPECT_EQ(validate_daemon_config(d).message(), "output.endpoint 'udp://x' is not tcp://, ipc:// or inproc://");
  d = DaemonConfig{};
  d.log_level = "loud";
  EXPECT_EQ(validate_daemon_config(d).message(),
            "log.level 'loud' is not trace, debug, info, warn, warning, error, critical or off");
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(DaemonConfig, ShippedConfigsParse) {
  const std::string dir = std::string(FGMCAL_SOURCE_DIR) + "/deploy/";
  auto sys = parse_daemon_config(slurp(dir + "fgmcald.toml"), "fgmcald.toml");
  ASSERT_TRUE(sys.is_ok()) << sys.status().message();
  EXPECT_EQ(sys.value().cal_dir, "/var/lib/fgmcal/cal");
  EXPECT_TRUE(sys.value().metrics_enabled);
  EXPECT_EQ(sys.value().metrics_address, "127.0.0.1");
  EXPECT_TRUE(validate_daemon_config(sys.value()).is_ok());
  for (const char* shard : {"scale-out/shard-a.toml", "scale-out/shard-b.toml"}) {
    auto c = parse_daemon_config(slurp(dir + shard), shard);
    ASSERT_TRUE(c.is_ok()) << c.status().message();
    EXPECT_FALSE(c.value().output_bind);
    EXPECT_FALSE(c.value().input_probes.empty());
  }
}

}  // namespace
}  // namespace fgmcal

namespace fgmcal {
namespace {

TEST(DaemonConfig, KeyFileIsACredentialThenNextToTheConfig) {
  char tmpl[] = "/tmp/fgmcal-cred-XXXXXX";
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string dir = tmpl;
  EXPECT_EQ(resolve_key_file("/etc/fgmcald/server.key", dir.c_str(), "/etc/fgmcald/fgmcald.toml"),
            "/etc/fgmcald/server.key");
  // No credential (or the unit's empty fallback): next to the config file.
  EXPECT_EQ(resolve_key_file("server.key", nullptr, "/etc/fgmcald/fgmcald.toml"), "/etc/fgmcald/server.key");
  { std::ofstream(dir + "/server.key") << "missing"; }  // the unit's SetCredential= fallback
  EXPECT_EQ(resolve_key_file("server.key", dir.c_str(), "/etc/fgmcald/fgmcald.toml"), "/etc/fgmcald/server.key");
  { std::ofstream(dir + "/server.key") << "public = \"x\"\n"; }
  EXPECT_EQ(resolve_key_file("server.key", dir.c_str(), "/etc/fgmcald/fgmcald.toml"), dir + "/server.key");
  EXPECT_EQ(resolve_key_file("server.key", nullptr, ""), "server.key");
  EXPECT_EQ(resolve_key_file("", dir.c_str(), "/etc/x.toml"), "");
  std::remove((dir + "/server.key").c_str());
  rmdir(dir.c_str());
}

}  // namespace
}  // namespace fgmcal

namespace fgmcal {
namespace {

// The keys are declared once (the parser's table); the reference table of
// docs/CONFIG.md and the embedded default document exactly that set.
TEST(DaemonConfigKeys, DocsAndTheEmbeddedDefaultNameExactlyTheParsersKeys) {
  std::set<std::string> keys;
  for (std::string_view k : daemon_config_keys()) keys.emplace(k);
  EXPECT_GE(keys.size(), 30u);
  std::ifstream f(std::string(FGMCAL_SOURCE_DIR) + "/docs/CONFIG.md");
  ASSERT_TRUE(f) << "docs/CONFIG.md";
  std::set<std::string> documented;
  std::string line;
  bool in_daemon_table = true;
  while (std::getline(f, line)) {
    if (line.rfind("## ", 0) == 0) in_daemon_table = false;  // later sections are other programs
    if (in_daemon_table && line.rfind("| `", 0) == 0) documented.insert(line.substr(3, line.find('`', 3) - 3));
  }
  EXPECT_EQ(documented, keys);
  // The default: every key, set or shown commented out ("# key = ..."), under its [section].
  std::set<std::string> in_default;
  std::string section;
  std::istringstream d{std::string(default_config_toml())};
  while (std::getline(d, line)) {
    if (line.rfind("[", 0) == 0) section = line.substr(1, line.find(']') - 1);
    std::string body = line.rfind("# ", 0) == 0 ? line.substr(2) : line;
    const size_t eq = body.find(" = ");
    if (section.empty() || eq == std::string::npos || body.empty() || body[0] == ' ') continue;
    in_default.insert(section + "." + body.substr(0, eq));
  }
  EXPECT_EQ(in_default, keys);
  // And each key the parser knows is accepted by it (no row without a reader).
  for (const std::string& k : keys) {
    const std::string sec = k.substr(0, k.find('.')), name = k.substr(k.find('.') + 1);
    auto r = parse_daemon_config("[" + sec + "]\n" + name + " = 12345678\n", "x.toml");
    if (!r.is_ok()) {
      EXPECT_EQ(r.status().message().find("unknown key"), std::string::npos) << k;
    }
  }
}

// load_daemon_config: file over the default, flags over the file.
struct TempConfig {
  std::string path;
  explicit TempConfig(const std::string& text) {
    char tmpl[] = "/tmp/fgmcald_cfg_XXXXXX";
    const int fd = mkstemp(tmpl);
    path = tmpl;
    std::ofstream(path) << text;
    close(fd);
  }
  ~TempConfig() { unlink(path.c_str()); }
};

TEST(DaemonFlags, AFlagWinsOverTheFileWhichWinsOverTheDefault) {
  TempConfig file(
      "[input]\nendpoint = \"ipc:///tmp/from-file\"\n[ring]\nslots = 8\npolicy = \"drop-oldest\"\n"
      "[calibration]\naveraging_mode = 3\n");
  DaemonFlags f;
  f.config_path = file.path;
  auto c = load_daemon_config(f, nullptr);
  ASSERT_TRUE(c.is_ok()) << c.status().message();
  EXPECT_EQ(c.value().input_endpoint, "ipc:///tmp/from-file");
  EXPECT_EQ(c.value().ring_slots, 8u);
  EXPECT_EQ(c.value().output_endpoint, "tcp://127.0.0.1:7601");  // the default's
  f.input = "ipc:///tmp/from-flag";
  f.policy = "drop-newest";
  f.ring_slots = 16;
  f.output_connect = true;
  f.metrics = "127.0.0.1:9999";
  f.probes = {"thb"};
  c = load_daemon_config(f, nullptr);
  ASSERT_TRUE(c.is_ok()) << c.status().message();
  EXPECT_EQ(c.value().input_endpoint, "ipc:///tmp/from-flag");
  EXPECT_EQ(c.value().policy, OverflowPolicy::kDropNewest);
  EXPECT_EQ(c.value().ring_slots, 16u);
  EXPECT_FALSE(c.value().output_bind);
  EXPECT_TRUE(c.value().metrics_enabled);
  EXPECT_EQ(c.value().metrics_address, "127.0.0.1");
  EXPECT_EQ(c.value().metrics_port, 9999);
  EXPECT_EQ(c.value().input_probes, std::vector<std::string>{"thb"});
  EXPECT_EQ(c.value().cal.averaging_mode, 3u);
}

TEST(DaemonFlags, AProfileFlagReplacesTheCalibrationOptionsButKeepsTheAveragingModeAndSingleFlagsWin) {
  TempConfig file("[calibration]\naveraging_mode = 3\nfilter_model = \"none\"\n");
  DaemonFlags f;
  f.config_path = file.path;
  f.profile = "spedas";
  auto c = load_daemon_config(f, nullptr);
  ASSERT_TRUE(c.is_ok()) << c.status().message();
  EXPECT_EQ(c.value().cal.profile, Profile::kSpedas);
  EXPECT_EQ(c.value().cal.filter_model, FilterModel::kSpedas);  // the profile's, over the file's
  EXPECT_EQ(c.value().cal.kr_mode, KrMode::kFixed);
  EXPECT_TRUE(c.value().cal.dac_correction);
  EXPECT_EQ(c.value().cal.spin_tone, SpinToneMode::kLive);  // the profile's exact removal, live here
  EXPECT_EQ(c.value().cal.averaging_mode, 3u);
  f.kr = "header";
  f.dac = "off";
  f.spin_tone = "off";
  f.filter_model = "seed-calmd";
  c = load_daemon_config(f, nullptr);
  ASSERT_TRUE(c.is_ok()) << c.status().message();
  EXPECT_EQ(c.value().cal.kr_mode, KrMode::kHeader);
  EXPECT_FALSE(c.value().cal.dac_correction);
  EXPECT_EQ(c.value().cal.spin_tone, SpinToneMode::kOff);
  EXPECT_EQ(c.value().cal.filter_model, FilterModel::kSeedCalmd);
}

TEST(DaemonFlags, BadFlagsAndFilesNameTheirPlace) {
  DaemonFlags f;
  f.metrics = "9464";
  EXPECT_EQ(load_daemon_config(f, nullptr).status().message(), "--metrics '9464': expected ADDRESS:PORT");
  f = {};
  f.kr = "auto";
  EXPECT_EQ(load_daemon_config(f, nullptr).status().message(), "--kr 'auto' is not header or fixed");
  f = {};
  f.log_level = "loud";
  EXPECT_NE(load_daemon_config(f, nullptr).status().message().find("log.level 'loud'"), std::string::npos);
  f = {};
  f.input = "udp://x";
  EXPECT_NE(load_daemon_config(f, nullptr).status().message().find("input.endpoint 'udp://x'"), std::string::npos);
  TempConfig bad("[ring]\nslots = 0\n");
  f = {};
  f.config_path = bad.path;
  EXPECT_NE(load_daemon_config(f, nullptr).status().message().find(bad.path + ": ring.slots"), std::string::npos);
  f.config_path = bad.path + ".missing";
  EXPECT_NE(load_daemon_config(f, nullptr).status().message().find("cannot open"), std::string::npos);
}

TEST(DaemonFlags, TheKeyFileIsResolvedAgainstTheCredentialsDirectory) {
  char dir[] = "/tmp/fgmcald_cred_XXXXXX";
  ASSERT_NE(mkdtemp(dir), nullptr);
  const std::string key = std::string(dir) + "/server.key";
  std::ofstream(key) << "x";
  TempConfig file("[security]\nkey_file = \"server.key\"\n");
  DaemonFlags f;
  f.config_path = file.path;
  auto c = load_daemon_config(f, dir);
  ASSERT_TRUE(c.is_ok()) << c.status().message();
  EXPECT_EQ(c.value().curve_key_file, key);
  unlink(key.c_str());
  rmdir(dir);
}

}  // namespace
}  // namespace fgmcal
