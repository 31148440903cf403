#include "tests/testing/occupied_path.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <fstream>

#include "tests/testing/files.h"

namespace taxirl::testutil {

std::string_view OccupantName(Occupant occupant) {
  switch (occupant) {
    case Occupant::kRegularFile:
      return "a regular file";
    case Occupant::kSymbolicLink:
      return "a symbolic link";
    case Occupant::kFifo:
      return "a FIFO";
    case Occupant::kDeviceNode:
      return "a character device";
  }
  return "?";
}

std::optional<std::string> MakeOccupant(Occupant occupant, const std::filesystem::path& path) {
  switch (occupant) {
    case Occupant::kRegularFile:
      std::ofstream(path) << "an earlier run's work";
      EXPECT_TRUE(std::filesystem::is_regular_file(path)) << path;
      return std::nullopt;
    case Occupant::kSymbolicLink:
      EXPECT_EQ(::symlink("/dev/null", path.c_str()), 0) << path;
      return std::nullopt;
    case Occupant::kFifo:
      EXPECT_EQ(::mkfifo(path.c_str(), 0600), 0) << path;
      return std::nullopt;
    case Occupant::kDeviceNode:
      if (::geteuid() != 0) return "a device node needs root to make (mknod)";
      EXPECT_EQ(::mknod(path.c_str(), S_IFCHR | 0600, ::makedev(1, 3)), 0) << path;
      return std::nullopt;
  }
  return "unknown occupant";
}

std::optional<Entry> EntryAt(const std::filesystem::path& path) {
  struct stat info {};
  if (::lstat(path.c_str(), &info) != 0) return std::nullopt;
  Entry entry{.inode = info.st_ino, .type = info.st_mode & S_IFMT, .content = ""};
  if (S_ISREG(info.st_mode)) entry.content = ReadFile(path);
  if (S_ISLNK(info.st_mode)) entry.content = std::filesystem::read_symlink(path).string();
  return entry;
}

}  // namespace taxirl::testutil
