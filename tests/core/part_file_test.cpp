#include "fgmcal/part_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace fgmcal {
namespace {

namespace fs = std::filesystem;

class PartFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/fgmcal-partfile-XXXXXX";
    dir_ = mkdtemp(tmpl);
  }
  void TearDown() override { fs::remove_all(dir_); }
  static std::string slurp(const std::string& p) {
    std::ifstream f(p, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  std::string dir_;
};

TEST_F(PartFileTest, TheFileAppearsUnderItsNameOnlyAtCommit) {
  const std::string path = dir_ + "/out.csv";
  auto p = PartFile::open(path, 4096);
  ASSERT_TRUE(p.is_ok()) << p.status().message();
  std::fputs("a,b\n1,2\n", p.value().file());
  EXPECT_FALSE(fs::exists(path));
  EXPECT_TRUE(fs::exists(path + ".part"));
  ASSERT_TRUE(p.value().commit().is_ok());
  EXPECT_EQ(slurp(path), "a,b\n1,2\n");
  EXPECT_FALSE(fs::exists(path + ".part"));
}

TEST_F(PartFileTest, OneNotCommittedLeavesNothingAndAnEarlierFileUntouched) {
  const std::string path = dir_ + "/out.csv";
  std::ofstream(path) << "the previous run\n";
  {
    auto p = PartFile::open(path);
    ASSERT_TRUE(p.is_ok());
    std::fputs("half", p.value().file());
  }
  EXPECT_FALSE(fs::exists(path + ".part"));
  EXPECT_EQ(slurp(path), "the previous run\n");
  auto q = PartFile::open(path);
  ASSERT_TRUE(q.is_ok());
  q.value().abandon();
  EXPECT_FALSE(fs::exists(path + ".part"));
  EXPECT_FALSE(q.value().commit().is_ok()) << "nothing left to commit";
}

TEST_F(PartFileTest, AFailedRenameNamesTheFileAndRemovesThePart) {
  const std::string path = dir_ + "/busy";
  fs::create_directories(path + "/inside");  // a non-empty directory cannot be renamed over
  auto p = PartFile::open(path);
  ASSERT_TRUE(p.is_ok());
  const Status st = p.value().commit();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find(path + ": cannot rename " + path + ".part"), std::string::npos) << st.message();
  EXPECT_FALSE(fs::exists(path + ".part"));
}

TEST_F(PartFileTest, ANamedOneIsRenamedForTheWriterThatMadeIt) {
  const std::string path = dir_ + "/rec.fgmrec";
  PartFile p = PartFile::named(path);
  EXPECT_EQ(p.file(), nullptr);
  std::ofstream(p.part()) << "frames";
  ASSERT_TRUE(p.commit().is_ok());
  EXPECT_EQ(slurp(path), "frames");
  PartFile q = PartFile::named(dir_ + "/other");
  std::ofstream(q.part()) << "x";
  PartFile moved = std::move(q);
  moved.abandon();
  EXPECT_FALSE(fs::exists(dir_ + "/other.part"));
}

TEST_F(PartFileTest, ADirectoryThatIsNotThereIsAClearError) {
  auto p = PartFile::open(dir_ + "/no/such/dir/out.csv");
  ASSERT_FALSE(p.is_ok());
  EXPECT_NE(p.status().message().find("out.csv.part: cannot open for writing"), std::string::npos)
      << p.status().message();
}

}  // namespace
}  // namespace fgmcal
