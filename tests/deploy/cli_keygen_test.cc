// `taxi keygen` run as a user runs it: the key files it writes and what it refuses.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/testing/program.h"

namespace {

namespace fs = std::filesystem;
using ::taxirl::testutil::kTaxiBinary;
using ::taxirl::testutil::ProgramResult;
using ::taxirl::testutil::RunProgram;
using ::testing::HasSubstr;
using ::testing::Not;

class CliKeygenTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "taxi-keygen-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
  }
  void TearDown() override { fs::remove_all(folder_); }

  ProgramResult Keygen(const std::string& name, bool force = false) {
    std::vector<std::string> argv = {kTaxiBinary,      "keygen", "--quiet", "--out",
                                     folder_.string(), "--name", name};
    if (force) argv.push_back("--force");
    return RunProgram(argv);
  }

  fs::path folder_;
};

TEST_F(CliKeygenTest, ForceReplacesAReadableKeyFileWithAPrivateOne) {
  const fs::path secret = folder_ / "learner.key";
  std::ofstream(secret) << "old keys\n";
  ASSERT_EQ(::chmod(secret.c_str(), 0644), 0);
  ProgramResult r = Keygen("learner");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("exists; --force overwrites it"));
  r = Keygen("learner", /*force=*/true);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  struct stat info {};
  ASSERT_EQ(::stat(secret.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
  EXPECT_TRUE(fs::exists(folder_ / "learner.pub"));
}

// A name the system cannot stat (over NAME_MAX) is a failure that says so, not an
// exception that ends the program.
TEST_F(CliKeygenTest, ANameTheSystemRefusesIsAFailureNotACrash) {
  const ProgramResult r = Keygen(std::string(300, 'k'));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("cannot check"));
  EXPECT_THAT(r.err, HasSubstr("File name too long"));
  EXPECT_THAT(r.err, Not(HasSubstr("terminate")));
}

}  // namespace
