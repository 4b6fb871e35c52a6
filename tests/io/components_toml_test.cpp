#include "fgmcal/components_toml.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <filesystem>
#include <fstream>

namespace fgmcal {
namespace {

const std::string kDir = std::string(FGMCAL_SOURCE_DIR) + "/deploy/preflight/";

TEST(Components, EveryShippedProbeFileRefusesItsMissingValues) {
  for (const char* p : {"tha", "thb", "thc", "thd", "the"}) {
    ComponentSources s;
    s.path = kDir + p + ".toml";
    auto r = load_components(s);
    ASSERT_FALSE(r.is_ok()) << p;
    EXPECT_NE(r.status().message().find(" is missing"), std::string::npos) << r.status().message();
    EXPECT_NE(r.status().message().find(s.path), std::string::npos) << r.status().message();
  }
  ComponentSources s;
  s.path = kDir + "tha.toml";
  EXPECT_EQ(load_components(s).status().message(),
            s.path +
                ": ofgm.z is missing (missing: not printed in the offset table (the section 4 example record "
                "implies -4)); supply it with --set ofgm.z=VALUE or an overlay");
}

TEST(Components, PrintedValuesAreReadAsPrinted) {
  ComponentSources s;
  s.path = kDir + "thc.toml";
  s.sets = {"unit.z_rotation_deg=0", "mprobe.deployed=[[1,0,0],[0,1,0],[0,0,1]]", "sc_offset.deployed=[0,0,0]"};
  auto r = load_components(s);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const CalComponents& c = r.value().components;
  EXPECT_EQ(c.ofgm, Eigen::Vector3d(-5, -7, -5));
  EXPECT_EQ(c.alpha, Eigen::Vector3d(-0.0021, -0.0041, -0.0049));
  EXPECT_EQ(c.beta_deg, Eigen::Vector3d(-0.1368, 0.1480, 0.5058));
  EXPECT_EQ(c.phi_sun_deg, 134.98);
  EXPECT_EQ(c.mspin(2, 0), -0.0031);
  EXPECT_EQ(c.mspin(0, 2), 0.0031);
  EXPECT_EQ(r.value().probe, "thc");
  s.boom = Boom::kStowed;
  s.sets.push_back("mprobe.stowed=[[1,0,0],[0,1,0],[0,0,1]]");
  s.sets.push_back("sc_offset.stowed=[0,0,0]");
  auto st = load_components(s);
  ASSERT_TRUE(st.is_ok()) << st.status().message();
  EXPECT_EQ(st.value().components.phi_sun_deg, 135.0);
}

TEST(Components, Section4OverlayReproducesTheDocumentRecord) {
  ComponentSources s;
  s.path = kDir + "tha.toml";
  s.overlays = {kDir + "assumed/tha_section4.toml"};
  auto r = load_components(s);
  ASSERT_TRUE(r.is_ok()) << r.status().message();
  const CalRecord rec = build_record(r.value().components);
  Eigen::Matrix3d doc;
  doc << 0.08291, -0.003200, -0.99635, -0.00041, -1.00000, 0.00116, -0.99654, -0.00292, -0.08448;
  EXPECT_LT((rec.matrix - doc).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(rec.offset[0], 3.61, 0.01);
  EXPECT_NEAR(rec.offset[1], 11.00, 0.01);
  EXPECT_NEAR(rec.offset[2], 5.35, 0.01);
}

TEST(Components, BadOverridesAreClearErrors) {
  ComponentSources s;
  s.path = kDir + "tha.toml";
  s.sets = {"ofgm.z"};
  EXPECT_EQ(load_components(s).status().message(), "--set 'ofgm.z': expected KEY=VALUE");
  s.sets = {"ofgm.z=[1,"};
  EXPECT_NE(load_components(s).status().message().find("--set 'ofgm.z=[1,': value is not a TOML value"),
            std::string::npos);
  s.sets = {"ofgm.z=\"abc\""};
  EXPECT_EQ(load_components(s).status().message(), s.path + ": ofgm.z must be a number");
  s.overlays = {kDir + "assumed/tha_section4.toml"};
  s.sets = {"mprobe.deployed=[[1,0],[0,1,0],[0,0,1]]"};
  EXPECT_EQ(load_components(s).status().message(), s.path + ": mprobe.deployed[0] must be an array of 3 numbers");
  s.sets = {"unit.order=[\"xy\",\"xy\",\"yz\"]"};
  EXPECT_EQ(load_components(s).status().message(), s.path + ": unit.order must list xy, xz, yz once each");
}

TEST(Components, BrokenTomlNamesLineAndColumn) {
  const auto path = std::filesystem::temp_directory_path() / "fgmcal_broken_components.toml";
  std::ofstream(path) << "probe = \"tha\"\n[ofgm\nx = 1\n";
  ComponentSources s;
  s.path = path.string();
  const std::string msg = load_components(s).status().message();
  EXPECT_EQ(msg.rfind(path.string() + ":2:", 0), 0u) << msg;
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace fgmcal
