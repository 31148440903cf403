// The run folder: its files written whole and durably through the FileSystem seam, so that
// a failed write leaves the old file and no temporary one behind; its folder made or
// refused with a Status.

#include "learner/training/run_folder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <string>

#include "tests/testing/fault_file_system.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;
using testutil::FaultFileSystem;

constexpr char kConfig[] = "/runs/a3c/config";

class RunFolderFilesTest : public ::testing::Test {
 protected:
  void SetUp() override { file_system_.AddFolder("/runs/a3c"); }
  FaultFileSystem file_system_;
};

TEST_F(RunFolderFilesTest, WriteTextFileSyncsTheFileRenamesItAndSyncsTheFolder) {
  ASSERT_TRUE(WriteTextFile(kConfig, "game = classic\n", file_system_).ok());
  EXPECT_EQ(file_system_.files(),
            (std::map<std::string, std::string>{{kConfig, "game = classic\n"}}));
  EXPECT_EQ(file_system_.access(kConfig), FileAccess::kShared);
  ASSERT_EQ(file_system_.synced().size(), 2u);
  EXPECT_THAT(file_system_.synced()[0], HasSubstr("/runs/a3c/config.tmp."));
  EXPECT_EQ(file_system_.synced()[1], "/runs/a3c");
}

// A fixed temporary name would be taken by another writer's leftover, or by a second
// writer of the same file; every write takes a name of its own.
TEST_F(RunFolderFilesTest, ALeftoverTemporaryFileOfAFixedNameIsLeftAlone) {
  file_system_.SetFile("/runs/a3c/config.tmp", "another writer's");
  ASSERT_TRUE(WriteTextFile(kConfig, "first\n", file_system_).ok());
  ASSERT_TRUE(WriteTextFile(kConfig, "second\n", file_system_).ok());
  EXPECT_EQ(file_system_.files(),
            (std::map<std::string, std::string>{{kConfig, "second\n"},
                                                {"/runs/a3c/config.tmp", "another writer's"}}));
}

TEST_F(RunFolderFilesTest, AFailedFsyncLeavesTheOldFileAndNoTemporary) {
  ASSERT_TRUE(WriteTextFile(kConfig, "old\n", file_system_).ok());
  file_system_.faults.fail_sync = true;
  const Status status = WriteTextFile(kConfig, "new\n", file_system_);
  EXPECT_EQ(status.code(), Status::Code::kIoError);
  EXPECT_THAT(status.message(), HasSubstr("'/runs/a3c/config' not written: cannot fsync"));
  EXPECT_EQ(file_system_.files(), (std::map<std::string, std::string>{{kConfig, "old\n"}}));
}

TEST_F(RunFolderFilesTest, AFullDiskLeavesTheOldFileAndNoTemporary) {
  ASSERT_TRUE(WriteTextFile(kConfig, "old\n", file_system_).ok());
  file_system_.faults.capacity_bytes = 6;
  const Status status = WriteTextFile(kConfig, "a longer new text\n", file_system_);
  EXPECT_THAT(status.message(), HasSubstr("No space left on device"));
  EXPECT_EQ(file_system_.files(), (std::map<std::string, std::string>{{kConfig, "old\n"}}));
}

TEST_F(RunFolderFilesTest, AFailedFolderSyncIsReportedAfterTheRename) {
  file_system_.faults.fail_folder_sync = true;
  const Status status = WriteTextFile(kConfig, "new\n", file_system_);
  EXPECT_THAT(status.message(), HasSubstr("written but not durable"));
  EXPECT_EQ(file_system_.files().at(kConfig), "new\n");
}

// A name the system cannot even stat (a component over NAME_MAX) is an IoError, not a
// std::filesystem exception past the Status.
TEST(MakeRunDirTest, ANameTheSystemRefusesIsAnErrorNotAnException) {
  const std::string too_long =
      (std::filesystem::temp_directory_path() / std::string(300, 'r')).string();
  for (RunDirUse use : {RunDirUse::kExisting, RunDirUse::kFresh}) {
    const Result<std::string> made = MakeRunDir(too_long, use);
    ASSERT_FALSE(made.ok());
    EXPECT_EQ(made.status().code(), Status::Code::kIoError);
    EXPECT_THAT(made.status().message(), HasSubstr("File name too long"));
  }
}

}  // namespace
}  // namespace taxirl
