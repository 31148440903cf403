// PosixFileSystem when the process has no file descriptor free: it waits for one (a burst
// of connections holds them for a moment) and reports the shortage only after its wait.
#include "common/file_system.h"

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

namespace taxirl {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Takes every free descriptor under a lowered soft limit; gives them back at the end.
class DescriptorShortageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("taxirl-fd-test-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved_), 0);
    rlimit lowered = saved_;
    lowered.rlim_cur = 64;
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &lowered), 0);
    while (true) {
      const int fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
      if (fd < 0) break;
      held_.push_back(fd);
    }
    ASSERT_EQ(errno, EMFILE);
    ASSERT_FALSE(held_.empty());
  }

  void TearDown() override {
    for (int fd : held_) ::close(fd);
    ::setrlimit(RLIMIT_NOFILE, &saved_);
    fs::remove_all(dir_);
  }

  fs::path dir_;
  rlimit saved_{};
  std::vector<int> held_;
};

TEST_F(DescriptorShortageTest, AFileIsCreatedOnceADescriptorIsFreed) {
  // Whenever the descriptor comes back (before the first try or during the wait), the
  // file is created: nothing is freed by the file system itself.
  std::thread frees([this] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    ::close(held_.back());
  });
  auto file = PosixFileSystem().CreateNewFile((dir_ / "checkpoint.tmp").string());
  frees.join();
  held_.pop_back();
  ASSERT_TRUE(file.ok()) << file.status().message();
  const std::string bytes = "taxirl";
  EXPECT_TRUE((*file)->Append(bytes).ok());
  EXPECT_TRUE((*file)->Close().ok());
  EXPECT_EQ(fs::file_size(dir_ / "checkpoint.tmp"), bytes.size());
}

TEST_F(DescriptorShortageTest, ALastingShortageIsReportedAfterTheWait) {
  auto file = PosixFileSystem().CreateNewFile((dir_ / "checkpoint.tmp").string());
  ASSERT_FALSE(file.ok());
  EXPECT_THAT(file.status().message(), HasSubstr("Too many open files"));
  EXPECT_THAT(file.status().message(), HasSubstr("checkpoint.tmp"));
  // The other calls that open a descriptor say the same.
  EXPECT_THAT(PosixFileSystem().SyncFolder(dir_.string()).message(),
              HasSubstr("Too many open files"));
  EXPECT_THAT(PosixFileSystem().ListFolder(dir_.string()).status().message(),
              HasSubstr("Too many open files"));
}

}  // namespace
}  // namespace taxirl
