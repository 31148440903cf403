// What may already stand where a program writes a file, made for a test in its own folder:
// a regular file, a symbolic link to /dev/null, a FIFO, or a character device node with
// /dev/null's numbers (root only: mknod needs it). Each is harmless to write to, so a
// program that wrongly writes through one damages nothing outside the test's folder.
//
// A test records the entry (EntryAt) before the program runs and compares it after: the
// same inode, type and bytes (a regular file) or target (a link) mean it was left alone.
#pragma once

#include <sys/types.h>

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace taxirl::testutil {

enum class Occupant { kRegularFile, kSymbolicLink, kFifo, kDeviceNode };
inline constexpr std::array<Occupant, 4> kOccupants = {
    Occupant::kRegularFile, Occupant::kSymbolicLink, Occupant::kFifo, Occupant::kDeviceNode};

// "a regular file", "a symbolic link", "a FIFO", "a character device": as the programs'
// errors name the kind.
std::string_view OccupantName(Occupant occupant);

// Makes `occupant` at `path` (which must not exist). Returns why it could not be made here
// (a device node when not root), for the test to skip that case with; fails the test on
// any other error.
std::optional<std::string> MakeOccupant(Occupant occupant, const std::filesystem::path& path);

// An entry as lstat(2) sees it, and what it holds.
struct Entry {
  ino_t inode = 0;
  mode_t type = 0;      // st_mode & S_IFMT
  std::string content;  // a regular file's bytes, a link's target; "" otherwise
  bool operator==(const Entry&) const = default;
};

// The entry at `path` (never read through a FIFO or a device); std::nullopt when none.
std::optional<Entry> EntryAt(const std::filesystem::path& path);

}  // namespace taxirl::testutil
