// PosixFileSystem when the process has no file descriptor free: it waits for one (a burst
// of connections holds them for a moment) and reports the shortage only after its wait.
#include "common/files/file_system.h"

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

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
    auto warm = PosixFileSystem().CreateNewFile((dir_ / "warm").string());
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
  auto file = PosixFileSystem().CreateNewFile((dir_ / "checkpoint.tmp").string());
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
  auto file = PosixFileSystem().CreateNewFile((dir_ / "checkpoint.tmp").string());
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

}  // namespace
}  // namespace taxirl
