// The file side of checkpoints (common/files/checkpoint_file.cc):
// faults injected through FaultFileSystem, and the real file system's special files.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "common/files/checkpoint.h"
#include "common/files/file_system.h"
#include "common/net/actor_critic_net.h"
#include "tests/testing/fault_file_system.h"
#include "tests/testing/occupied_path.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;
using testutil::FaultFileSystem;

// A complete checkpoint of a small network: RMSProp with a zero state.
Checkpoint TinyCheckpoint(std::vector<int> hidden = {4}) {
  Checkpoint checkpoint;
  checkpoint.game.game = Game::kClassic;
  checkpoint.shape.game = Game::kClassic;
  checkpoint.shape.hidden = std::move(hidden);
  ActorCriticNet net(checkpoint.shape, 1);
  net.Initialize(3);
  checkpoint.weights = net.parameters();
  checkpoint.optimizer.kind = OptimizerKind::kRmsProp;
  checkpoint.optimizer.state = {Eigen::VectorXf::Zero(net.num_parameters())};
  return checkpoint;
}

constexpr char kFolder[] = "/runs";
constexpr char kPath[] = "/runs/run.ckpt";

class CheckpointFaultTest : public ::testing::Test {
 protected:
  void SetUp() override {
    file_system_.AddFolder(kFolder);
    ASSERT_TRUE(SaveCheckpoint(TinyCheckpoint(), kPath, file_system_).ok());
    old_bytes_ = file_system_.files().at(kPath);
  }
  // The old checkpoint is still there, byte for byte, and nothing else is.
  void ExpectOldFileIntactAndNoTemporary() {
    ASSERT_EQ(file_system_.files().size(), 1u);
    EXPECT_EQ(file_system_.files().at(kPath), old_bytes_);
    Result<Checkpoint> loaded = LoadCheckpoint(kPath, {}, file_system_);
    EXPECT_TRUE(loaded.ok()) << loaded.status().ToString();
  }

  FaultFileSystem file_system_;
  std::string old_bytes_;
};

TEST_F(CheckpointFaultTest, FullDiskLeavesTheOldFileIntact) {
  file_system_.faults.capacity_bytes = old_bytes_.size() + 1024;
  const Status status = SaveCheckpoint(TinyCheckpoint({64, 64}), kPath, file_system_);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), Status::Code::kIoError);
  EXPECT_THAT(status.message(), HasSubstr(kPath));
  EXPECT_THAT(status.message(), HasSubstr("No space left on device"));
  ExpectOldFileIntactAndNoTemporary();
}

TEST_F(CheckpointFaultTest, FailedFsyncLeavesTheOldFileIntact) {
  file_system_.faults.fail_sync = true;
  const Status status = SaveCheckpoint(TinyCheckpoint({8}), kPath, file_system_);
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("cannot fsync"));
  ExpectOldFileIntactAndNoTemporary();
}

TEST_F(CheckpointFaultTest, FailedRenameLeavesTheOldFileIntact) {
  file_system_.faults.fail_rename = true;
  const Status status = SaveCheckpoint(TinyCheckpoint({8}), kPath, file_system_);
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("cannot rename"));
  ExpectOldFileIntactAndNoTemporary();
}

TEST_F(CheckpointFaultTest, FailedFolderSyncIsReportedAfterTheRename) {
  file_system_.faults.fail_folder_sync = true;
  const Status status = SaveCheckpoint(TinyCheckpoint({8}), kPath, file_system_);
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("not durable"));
  // The new file is in place (the rename happened); only its durability is in doubt.
  Result<Checkpoint> loaded = LoadCheckpoint(kPath, {}, file_system_);
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ(loaded->shape.hidden, std::vector<int>{8});
}

TEST_F(CheckpointFaultTest, ShortReadIsCorruptionNotACrash) {
  for (uint64_t bytes : {uint64_t{0}, uint64_t{10}, uint64_t{24}, uint64_t{100}}) {
    file_system_.faults.short_read_bytes = bytes;
    Result<Checkpoint> loaded = LoadCheckpoint(kPath, {}, file_system_);
    ASSERT_FALSE(loaded.ok()) << bytes;
    EXPECT_EQ(loaded.status().code(), Status::Code::kCorruption) << bytes;
    EXPECT_THAT(loaded.status().message(), HasSubstr("truncated"));
  }
}

TEST_F(CheckpointFaultTest, AnExistingCheckpointIsRefusedUnlessReused) {
  Status status = PrepareCheckpointPath(kPath, ExistingCheckpoint::kRefuse, nullptr, file_system_);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), Status::Code::kFailedPrecondition);
  EXPECT_THAT(status.message(), HasSubstr("already exists"));
  EXPECT_THAT(status.message(), HasSubstr("--resume"));
  EXPECT_THAT(status.message(), HasSubstr("--force"));
  EXPECT_TRUE(PrepareCheckpointPath(kPath, ExistingCheckpoint::kReuse, nullptr, file_system_).ok());
  EXPECT_TRUE(
      PrepareCheckpointPath("/runs/new.ckpt", ExistingCheckpoint::kRefuse, nullptr, file_system_)
          .ok());
}

// Neither --resume nor --force lets a run put its checkpoint in the place of a link, a FIFO
// or a device.
TEST_F(CheckpointFaultTest, ALinkAFifoOrADeviceIsRefusedWhateverTheRunMayReuse) {
  for (const FileKind kind : {FileKind::kSymbolicLink, FileKind::kFifo, FileKind::kCharacterDevice,
                              FileKind::kBlockDevice, FileKind::kSocket}) {
    file_system_.AddSpecial("/runs/special.ckpt", kind);
    for (const ExistingCheckpoint existing :
         {ExistingCheckpoint::kRefuse, ExistingCheckpoint::kReuse}) {
      const Status status =
          PrepareCheckpointPath("/runs/special.ckpt", existing, nullptr, file_system_);
      EXPECT_EQ(status.code(), Status::Code::kInvalidArgument) << FileKindName(kind);
      EXPECT_EQ(status.message(), "checkpoint '/runs/special.ckpt': required a regular file, got " +
                                      std::string(FileKindName(kind)));
    }
    const Status saved = SaveCheckpoint(TinyCheckpoint(), "/runs/special.ckpt", file_system_);
    EXPECT_THAT(saved.message(),
                HasSubstr("required a regular file, got " + std::string(FileKindName(kind))));
    EXPECT_EQ(file_system_.specials().at("/runs/special.ckpt"), kind);
    ExpectOldFileIntactAndNoTemporary();
  }
}

TEST_F(CheckpointFaultTest, AnUnwritableFolderIsReportedAtTheStart) {
  file_system_.faults.unwritable_folders.insert(kFolder);
  const Status status =
      PrepareCheckpointPath("/runs/new.ckpt", ExistingCheckpoint::kRefuse, nullptr, file_system_);
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("/runs/new.ckpt"));
  EXPECT_THAT(status.message(), HasSubstr("Permission denied"));
  EXPECT_FALSE(
      PrepareCheckpointPath("/missing/new.ckpt", ExistingCheckpoint::kRefuse, nullptr, file_system_)
          .ok());
}

// The pid of a process that has exited and been reaped: its temporary files are stale.
pid_t DeadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

TEST_F(CheckpointFaultTest, StaleTemporaryFilesOfDeadWritersAreRemoved) {
  const std::string dead = std::to_string(DeadPid());
  const std::string alive = std::to_string(::getppid());  // the test runner: alive
  file_system_.SetFile("/runs/run.ckpt.tmp." + dead + ".0", "partial");
  file_system_.SetFile("/runs/run.ckpt.tmp." + dead + ".7", "partial");
  file_system_.SetFile("/runs/run.ckpt.tmp." + alive + ".0", "being written");
  file_system_.SetFile("/runs/other.ckpt.tmp." + dead + ".0", "another run's");
  file_system_.SetFile("/runs/run.ckpt.tmp.notapid", "not ours");
  int removed = -1;
  ASSERT_TRUE(
      PrepareCheckpointPath(kPath, ExistingCheckpoint::kReuse, &removed, file_system_).ok());
  EXPECT_EQ(removed, 2);
  std::vector<std::string> left;
  for (const auto& [path, bytes] : file_system_.files()) left.push_back(path);
  EXPECT_EQ(left, (std::vector<std::string>{"/runs/other.ckpt.tmp." + dead + ".0", "/runs/run.ckpt",
                                            "/runs/run.ckpt.tmp." + alive + ".0",
                                            "/runs/run.ckpt.tmp.notapid"}));
}

// --- The real file system's special files (a hang would meet the CTest TIMEOUT) -------------

class CheckpointSpecialFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "checkpoint_file.XXXXXX");
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }
  std::string Path(const std::string& name) const { return (folder_ / name).string(); }

  std::filesystem::path folder_;
};

TEST_F(CheckpointSpecialFileTest, ADirectoryIsRefusedClearly) {
  Result<Checkpoint> loaded = LoadCheckpoint(folder_.string());
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(loaded.status().message(), HasSubstr("required a regular file, got a directory"));
}

TEST_F(CheckpointSpecialFileTest, DevZeroIsRefusedWithoutReadingIt) {
  Result<Checkpoint> loaded = LoadCheckpoint("/dev/zero");
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("got a character device"));
}

TEST_F(CheckpointSpecialFileTest, AFifoIsRefusedWithoutHanging) {
  const std::string fifo = Path("run.ckpt");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Result<Checkpoint> loaded = LoadCheckpoint(fifo);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("got a FIFO"));
}

TEST_F(CheckpointSpecialFileTest, AFileOverTheLimitIsRefusedWithoutReadingIt) {
  // A sparse file: its size is over the limit, its blocks are not on disk.
  const std::string huge = Path("huge.ckpt");
  const int fd = ::open(huge.c_str(), O_WRONLY | O_CREAT, 0600);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::ftruncate(fd, static_cast<off_t>(kMaxCheckpointBytes + 1)), 0);
  ::close(fd);
  Result<Checkpoint> loaded = LoadCheckpoint(huge);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(loaded.status().message(), HasSubstr("required at most"));
}

TEST_F(CheckpointSpecialFileTest, RealFolderChecksAndStaleFiles) {
  const std::string path = Path("run.ckpt");
  ASSERT_TRUE(SaveCheckpoint(TinyCheckpoint(), path).ok());
  EXPECT_FALSE(PrepareCheckpointPath(path, ExistingCheckpoint::kRefuse).ok());
  const std::string stale = path + ".tmp." + std::to_string(DeadPid()) + ".3";
  std::ofstream(stale) << "partial";
  int removed = 0;
  ASSERT_TRUE(PrepareCheckpointPath(path, ExistingCheckpoint::kReuse, &removed).ok());
  EXPECT_EQ(removed, 1);
  EXPECT_FALSE(std::filesystem::exists(stale));
  EXPECT_TRUE(std::filesystem::exists(path));
  // Only the probe's absence shows it was cleaned up: the folder holds the checkpoint alone.
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(folder_),
                          std::filesystem::directory_iterator()),
            1);
  const Status missing =
      PrepareCheckpointPath(Path("no/such/run.ckpt"), ExistingCheckpoint::kRefuse);
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.message(), HasSubstr("No such file or directory"));
}

TEST_F(CheckpointSpecialFileTest, ALinkAFifoOrADeviceIsNeitherReusedNorReplaced) {
  for (const testutil::Occupant occupant : testutil::kOccupants) {
    if (occupant == testutil::Occupant::kRegularFile) continue;
    const std::string name(testutil::OccupantName(occupant));
    SCOPED_TRACE(name);
    const std::string path = Path("run.ckpt");
    if (std::optional<std::string> skipped = testutil::MakeOccupant(occupant, path)) {
      std::cout << "skipping " << name << ": " << *skipped << "\n";
      continue;
    }
    const std::optional<testutil::Entry> before = testutil::EntryAt(path);
    ASSERT_TRUE(before.has_value());
    const Status prepared = PrepareCheckpointPath(path, ExistingCheckpoint::kReuse);
    EXPECT_EQ(prepared.code(), Status::Code::kInvalidArgument);
    EXPECT_THAT(prepared.message(), HasSubstr("required a regular file, got " + name));
    EXPECT_FALSE(SaveCheckpoint(TinyCheckpoint(), path).ok());
    EXPECT_EQ(testutil::EntryAt(path), before);
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(folder_),
                            std::filesystem::directory_iterator()),
              1)
        << "no temporary file is left";
    std::filesystem::remove(path);
  }
}

}  // namespace
}  // namespace taxirl
