// PosixFileSystem when the process has no file descriptor free: it waits for one (a burst
// of connections holds them for a moment) and reports the shortage only after its wait.
// The modes files are created with, atomic replacement, and whole-line appends, on the real
// file system and on the fault-injecting fake.
#include "common/files/file_system.h"

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "tests/testing/fault_file_system.h"
#include "tests/testing/occupied_path.h"

namespace taxirl {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// A lowered soft limit on descriptors, all of which a test can take and give back.
//
// While every descriptor is taken, the test makes no call that UBSan checks for the first
// time: its vptr check opens a pipe on a cache miss, and without a descriptor it reports a
// false "invalid vptr". So the file system and its files are used once before (their
// vtables are then cached) and the results are checked after the descriptors are back.
class DescriptorShortageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("taxirl-fd-test-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    // Each kind of object the file system makes is made once while descriptors are free.
    auto warm = PosixFileSystem().CreateNewFile((dir_ / "warm").string(), FileAccess::kShared);
    ASSERT_TRUE(warm.ok()) << warm.status().message();
    ASSERT_TRUE((*warm)->Append(std::string("warm")).ok());
    ASSERT_TRUE((*warm)->Close().ok());
    ASSERT_TRUE(PosixFileSystem().ListFolder(dir_.string()).ok());
    ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved_), 0);
    rlimit lowered = saved_;
    lowered.rlim_cur = 64;
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &lowered), 0);
  }

  void TearDown() override {
    GiveBack();
    ::setrlimit(RLIMIT_NOFILE, &saved_);
    fs::remove_all(dir_);
  }

  // Opens descriptors until none is left; false if the limit was not what stopped it.
  bool TakeEveryDescriptor() {
    while (true) {
      const int fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
      if (fd < 0) return errno == EMFILE && !held_.empty();
      held_.push_back(fd);
    }
  }

  void GiveBack() {
    for (int fd : held_) ::close(fd);
    held_.clear();
  }

  fs::path dir_;
  rlimit saved_{};
  std::vector<int> held_;
};

// The descriptor the alarm frees (close(2) is async-signal-safe).
std::atomic<int> descriptor_to_free{-1};
void FreeOneDescriptor(int /*signal*/) { ::close(descriptor_to_free.exchange(-1)); }

TEST_F(DescriptorShortageTest, AFileIsCreatedOnceADescriptorIsFreed) {
  // An alarm, not a thread, gives a descriptor back 30 ms later: a thread's end makes a
  // virtual call UBSan has not checked yet. Whenever the descriptor comes back (before the
  // first try or during the wait), the file is created: the file system frees nothing.
  struct sigaction action {
  }, previous{};
  action.sa_handler = FreeOneDescriptor;
  ASSERT_EQ(::sigaction(SIGALRM, &action, &previous), 0);
  const bool taken = TakeEveryDescriptor();
  if (taken) {
    descriptor_to_free = held_.back();
    held_.pop_back();
  }
  itimerval alarm{};
  alarm.it_value.tv_usec = 30'000;
  ASSERT_EQ(::setitimer(ITIMER_REAL, &alarm, nullptr), 0);
  auto file =
      PosixFileSystem().CreateNewFile((dir_ / "checkpoint.tmp").string(), FileAccess::kShared);
  GiveBack();
  const itimerval off{};
  ::setitimer(ITIMER_REAL, &off, nullptr);
  ::sigaction(SIGALRM, &previous, nullptr);
  ASSERT_TRUE(taken);
  EXPECT_EQ(descriptor_to_free.load(), -1) << "the alarm has fired";
  ASSERT_TRUE(file.ok()) << file.status().message();
  const std::string bytes = "taxirl";
  EXPECT_TRUE((*file)->Append(bytes).ok());
  EXPECT_TRUE((*file)->Close().ok());
  EXPECT_EQ(fs::file_size(dir_ / "checkpoint.tmp"), bytes.size());
}

TEST_F(DescriptorShortageTest, ALastingShortageIsReportedAfterTheWait) {
  const bool taken = TakeEveryDescriptor();
  auto file =
      PosixFileSystem().CreateNewFile((dir_ / "checkpoint.tmp").string(), FileAccess::kShared);
  const Status synced = PosixFileSystem().SyncFolder(dir_.string());
  const Status listed = PosixFileSystem().ListFolder(dir_.string()).status();
  GiveBack();
  ASSERT_TRUE(taken);
  ASSERT_FALSE(file.ok());
  EXPECT_THAT(file.status().message(), HasSubstr("Too many open files"));
  EXPECT_THAT(file.status().message(), HasSubstr("checkpoint.tmp"));
  // The other calls that open a descriptor say the same.
  EXPECT_THAT(synced.message(), HasSubstr("Too many open files"));
  EXPECT_THAT(listed.message(), HasSubstr("Too many open files"));
}

// A fresh folder per test, for the real file system.
class PosixFileSystemTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "taxirl-fs-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  static std::string Read(const std::string& path) {
    auto bytes = PosixFileSystem().ReadRegularFile(path, 1 << 20);
    EXPECT_TRUE(bytes.ok()) << bytes.status().message();
    return bytes.ok() ? *bytes : "";
  }
  static mode_t Mode(const std::string& path) {
    struct stat info {};
    EXPECT_EQ(::stat(path.c_str(), &info), 0) << path;
    return info.st_mode & 0777;
  }

  fs::path dir_;
};

// A link, a FIFO or a device where a file is to go is refused, untouched, and the
// temporary file is gone; a regular file is replaced (the test above).
TEST_F(PosixFileSystemTest, WriteFileAtomicallyReplacesNothingButARegularFile) {
  for (const testutil::Occupant occupant : testutil::kOccupants) {
    if (occupant == testutil::Occupant::kRegularFile) continue;
    const std::string name(testutil::OccupantName(occupant));
    SCOPED_TRACE(name);
    const std::string path = Path("occupied");
    if (std::optional<std::string> skipped = testutil::MakeOccupant(occupant, path)) {
      std::cout << "skipping " << name << ": " << *skipped << "\n";
      continue;
    }
    const std::optional<testutil::Entry> before = testutil::EntryAt(path);
    ASSERT_TRUE(before.has_value());
    EXPECT_EQ(CheckReplaceableFile(PosixFileSystem(), path).code(), Status::Code::kInvalidArgument);
    const Status status = WriteFileAtomically(PosixFileSystem(), path, "new", FileAccess::kShared);
    EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
    EXPECT_EQ(status.message(), "'" + path + "' not written: required a regular file, got " + name);
    EXPECT_EQ(testutil::EntryAt(path), before);
    auto names = PosixFileSystem().ListFolder(dir_.string());
    ASSERT_TRUE(names.ok());
    EXPECT_EQ(*names, std::vector<std::string>{"occupied"}) << "no temporary file is left";
    fs::remove(path);
  }
  const Status folder =
      WriteFileAtomically(PosixFileSystem(), dir_.string(), "new", FileAccess::kShared);
  EXPECT_EQ(folder.code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(folder.message(), HasSubstr("required a regular file, got a directory"));
  EXPECT_TRUE(fs::is_directory(dir_));
}

TEST_F(PosixFileSystemTest, NothingOrARegularFileIsReplaceable) {
  EXPECT_TRUE(CheckReplaceableFile(PosixFileSystem(), Path("missing")).ok());
  { std::ofstream(Path("file")) << "bytes"; }
  EXPECT_TRUE(CheckReplaceableFile(PosixFileSystem(), Path("file")).ok());
  const Status folder = CheckReplaceableFile(PosixFileSystem(), dir_.string());
  EXPECT_EQ(folder.code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(folder.message(), HasSubstr(dir_.string()));
  EXPECT_THAT(folder.message(), HasSubstr("': required a regular file, got a directory"));
  EXPECT_EQ(CheckReplaceableFile(PosixFileSystem(), Path("file/below")).code(),
            Status::Code::kIoError)
      << "a path the system cannot look up is not taken for a missing file";
}

// The process's umask, read without changing it for longer than the call.
mode_t CurrentUmask() {
  const mode_t mask = ::umask(022);
  ::umask(mask);
  return mask;
}

TEST_F(PosixFileSystemTest, AnOwnerOnlyFileIsCreated0600WhateverTheUmask) {
  const mode_t saved = ::umask(0);
  auto file = PosixFileSystem().CreateNewFile(Path("secret"), FileAccess::kOwnerOnly);
  auto shared = PosixFileSystem().CreateNewFile(Path("shared"), FileAccess::kShared);
  ::umask(saved);
  ASSERT_TRUE(file.ok() && shared.ok());
  EXPECT_EQ(Mode(Path("secret")), 0600u);
  EXPECT_EQ(Mode(Path("shared")), 0644u);
}

TEST_F(PosixFileSystemTest, WriteFileAtomicallyReplacesAFileWithTheGivenAccessAndNoTemporary) {
  const std::string path = Path("key");
  { std::ofstream(path) << "old, readable by all"; }
  ASSERT_EQ(::chmod(path.c_str(), 0666), 0);
  const mode_t umask_before = CurrentUmask();
  ASSERT_TRUE(WriteFileAtomically(PosixFileSystem(), path, "new", FileAccess::kOwnerOnly).ok());
  EXPECT_EQ(CurrentUmask(), umask_before);
  EXPECT_EQ(Read(path), "new");
  EXPECT_EQ(Mode(path), 0600u);
  auto names = PosixFileSystem().ListFolder(dir_.string());
  ASSERT_TRUE(names.ok());
  EXPECT_EQ(*names, std::vector<std::string>{"key"});
}

TEST_F(PosixFileSystemTest, AppendLineCreatesTheFileAndAddsWholeLines) {
  const std::string path = Path("metrics.jsonl");
  const mode_t saved = ::umask(0);
  const Status created = PosixFileSystem().AppendLine(path, R"({"event":"header"})");
  ::umask(saved);
  ASSERT_TRUE(created.ok()) << created.message();
  ASSERT_TRUE(PosixFileSystem().AppendLine(path, R"({"event":"check"})").ok());
  EXPECT_EQ(Read(path), "{\"event\":\"header\"}\n{\"event\":\"check\"}\n");
  EXPECT_EQ(Mode(path), 0644u);
}

TEST_F(PosixFileSystemTest, AppendLineRefusesALineWithANewline) {
  const Status status = PosixFileSystem().AppendLine(Path("log"), "two\nlines");
  EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
  EXPECT_FALSE(fs::exists(Path("log")));
}

TEST_F(PosixFileSystemTest, AppendLineInAMissingFolderSaysWhere) {
  const Status status = PosixFileSystem().AppendLine(Path("missing/log"), "line");
  EXPECT_EQ(status.code(), Status::Code::kIoError);
  EXPECT_THAT(status.message(), HasSubstr("missing/log"));
}

// A file size limit (RLIMIT_FSIZE) makes the write stop part way, as a full disk does: the
// part already written is cut off again.
TEST_F(PosixFileSystemTest, AppendLineThatFailsPartWayLeavesTheFileAsItWas) {
  const std::string path = Path("metrics.jsonl");
  ASSERT_TRUE(PosixFileSystem().AppendLine(path, "first").ok());
  struct sigaction ignore {
  }, previous{};
  ignore.sa_handler = SIG_IGN;
  ASSERT_EQ(::sigaction(SIGXFSZ, &ignore, &previous), 0);
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  rlimit lowered = saved;
  lowered.rlim_cur = 16;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &lowered), 0);
  const Status status = PosixFileSystem().AppendLine(path, "a line longer than the limit");
  ::setrlimit(RLIMIT_FSIZE, &saved);
  ::sigaction(SIGXFSZ, &previous, nullptr);
  EXPECT_EQ(status.code(), Status::Code::kIoError);
  EXPECT_THAT(status.message(), HasSubstr("cannot write"));
  EXPECT_EQ(Read(path), "first\n");
}

// The fake keeps the seam's contract: a line goes in whole or not at all.
TEST(FaultFileSystemTest, AppendLineOnAFullDiskLeavesTheFileAsItWas) {
  testutil::FaultFileSystem file_system;
  file_system.AddFolder("/run");
  ASSERT_TRUE(file_system.AppendLine("/run/metrics.jsonl", "first").ok());
  file_system.faults.capacity_bytes = 10;
  const Status status = file_system.AppendLine("/run/metrics.jsonl", "second line");
  EXPECT_THAT(status.message(), HasSubstr("No space left on device"));
  EXPECT_EQ(file_system.files().at("/run/metrics.jsonl"), "first\n");
  EXPECT_EQ(file_system.synced(), (std::vector<std::string>{"/run", "/run/metrics.jsonl"}));
}

TEST(FaultFileSystemTest, WriteFileAtomicallySyncsTheFileThenTheFolder) {
  testutil::FaultFileSystem file_system;
  file_system.AddFolder("/run");
  ASSERT_TRUE(WriteFileAtomically(file_system, "/run/report.json", "{}", FileAccess::kShared).ok());
  ASSERT_EQ(file_system.synced().size(), 2u);
  EXPECT_THAT(file_system.synced()[0], HasSubstr("/run/report.json.tmp."));
  EXPECT_EQ(file_system.synced()[1], "/run");
  EXPECT_EQ(file_system.files(), (std::map<std::string, std::string>{{"/run/report.json", "{}"}}));
  EXPECT_EQ(file_system.access("/run/report.json"), FileAccess::kShared);
}

TEST(FaultFileSystemTest, WriteFileAtomicallyLeavesALinkAFifoOrADeviceAsItIs) {
  for (const FileKind kind : {FileKind::kSymbolicLink, FileKind::kFifo, FileKind::kCharacterDevice,
                              FileKind::kBlockDevice, FileKind::kSocket}) {
    SCOPED_TRACE(std::string(FileKindName(kind)));
    testutil::FaultFileSystem file_system;
    file_system.AddSpecial("/run/out", kind);
    const Status status = WriteFileAtomically(file_system, "/run/out", "{}", FileAccess::kShared);
    EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
    EXPECT_EQ(status.message(), "'/run/out' not written: required a regular file, got " +
                                    std::string(FileKindName(kind)));
    EXPECT_EQ(file_system.specials(), (std::map<std::string, FileKind>{{"/run/out", kind}}));
    EXPECT_TRUE(file_system.files().empty()) << "the temporary file is removed";
  }
}

}  // namespace
}  // namespace taxirl
