// The name tables: each value has one printed name that parses back to it,
// aliases parse but are never printed, and the lists the CLI and messages
// use are the table's, in order.
#include "fgmcal/names.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "fgmcal/cal_math.h"
#include "fgmcal/fgm_header.h"
#include "fgmcal/probe.h"

namespace fgmcal {
namespace {

template <typename E, size_t N>
void expect_round_trip(const NameTable<E, N>& t, size_t values) {
  std::set<std::string> printed;
  for (size_t v = 0; v < values; ++v) {
    const E e = static_cast<E>(v);
    const std::string name = t.name(e);
    EXPECT_NE(name, "?") << "value " << v << " has no name";
    EXPECT_EQ(t.parse(name), e) << name;
    printed.insert(name);
  }
  EXPECT_EQ(printed.size(), values) << "two values print the same name";
  EXPECT_EQ(t.parse(""), std::nullopt);
  EXPECT_EQ(t.parse("no-such-name"), std::nullopt);
}

TEST(Names, EveryEnumValueHasANameThatParsesBack) {
  expect_round_trip(kFilterModelNames, 4);
  expect_round_trip(kKrModeNames, 2);
  expect_round_trip(kProfileNames, 2);
  expect_round_trip(kSpinToneModeNames, 3);
  expect_round_trip(kDataTypeNames, 3);
  expect_round_trip(kLogLevelNames, 7);
}

TEST(Names, TheNamesAreTheOnesTheDocumentsUse) {
  EXPECT_STREQ(filter_model_name(FilterModel::kSeedCalmd), "seed-calmd");
  EXPECT_STREQ(spin_tone_mode_name(SpinToneMode::kExact), "on");
  EXPECT_STREQ(data_type_name(DataType::kFge), "fge");
  EXPECT_EQ(parse_data_type("FGH"), DataType::kFgh);  // CSV columns are case-insensitive
  EXPECT_EQ(kSwitchNames.parse("on"), true);
  EXPECT_EQ(kSwitchNames.parse("off"), false);
  EXPECT_EQ(kSwitchNames.parse("yes"), std::nullopt);
}

TEST(Names, AnAliasParsesButTheFirstNameIsPrinted) {
  EXPECT_EQ(kLogLevelNames.parse("warning"), LogLevel::kWarn);
  EXPECT_EQ(kLogLevelNames.parse("warn"), LogLevel::kWarn);
  EXPECT_STREQ(kLogLevelNames.name(LogLevel::kWarn), "warn");
}

TEST(Names, ChoicesAndListsFollowTheTable) {
  EXPECT_EQ(kFilterModelNames.choices(), "seed | seed-calmd | spedas | none");
  EXPECT_EQ(kFilterModelNames.choices(", ", " or "), "seed, seed-calmd, spedas or none");
  EXPECT_EQ(kKrModeNames.names(), (std::vector<std::string>{"header", "fixed"}));
  EXPECT_EQ(probe_name_list(), (std::vector<std::string>{"tha", "thb", "thc", "thd", "the"}));
  EXPECT_EQ(cal_file_path("/var/lib/fgmcal/cal", 4), "/var/lib/fgmcal/cal/the_fgmcal.txt");
}

}  // namespace
}  // namespace fgmcal
