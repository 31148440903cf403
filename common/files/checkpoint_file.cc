// The file side of common/files/checkpoint.h: atomic saves, bounded loads and the start-of-run
// checks, all through the FileSystem seam.
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <filesystem>
#include <string>

#include "common/files/checkpoint.h"

namespace taxirl {
namespace {

// The pid of `<name>.tmp.<pid>.<n>` (WriteFileAtomically's temporary files), or 0 when `entry` is
// not such a name.
pid_t TemporaryWriter(const std::string& entry, const std::string& name) {
  const std::string prefix = name + std::string(kTemporaryInfix);
  if (entry.rfind(prefix, 0) != 0) return 0;
  const std::string_view rest = std::string_view(entry).substr(prefix.size());
  const size_t dot = rest.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 == rest.size()) return 0;
  pid_t pid = 0;
  const auto [end, error] = std::from_chars(rest.data(), rest.data() + dot, pid);
  if (error != std::errc() || end != rest.data() + dot || pid <= 0) return 0;
  for (char c : rest.substr(dot + 1)) {
    if (c < '0' || c > '9') return 0;
  }
  return pid;
}

bool ProcessAlive(pid_t pid) { return pid == ::getpid() || ::kill(pid, 0) == 0 || errno == EPERM; }

}  // namespace

Status SaveCheckpoint(const Checkpoint& checkpoint, const std::string& path,
                      FileSystem& file_system) {
  Result<std::string> bytes = SerializeCheckpoint(checkpoint);
  if (!bytes.ok()) {
    return Status::InvalidArgument("checkpoint '" + path +
                                   "' not written: " + bytes.status().message());
  }
  if (Status status = WriteFileAtomically(file_system, path, *bytes, FileAccess::kShared);
      !status.ok()) {
    return Status::IoError("checkpoint " + status.message());
  }
  return Status::Ok();
}

Result<Checkpoint> LoadCheckpoint(const std::string& path,
                                  const CheckpointExpectations& expectations,
                                  FileSystem& file_system) {
  Result<std::string> bytes = file_system.ReadRegularFile(path, kMaxCheckpointBytes);
  if (!bytes.ok()) {
    // The file system's message names the path already.
    const Status& status = bytes.status();
    return status.code() == Status::Code::kIoError
               ? Status::IoError("checkpoint '" + path + "': " + status.message())
               : Status::InvalidArgument("checkpoint " + status.message());
  }
  return ParseCheckpoint(*bytes, path, expectations);
}

Status PrepareCheckpointPath(const std::string& path, ExistingCheckpoint existing, int* removed,
                             FileSystem& file_system) {
  if (removed != nullptr) *removed = 0;
  const std::string folder = FolderOf(path);
  if (Status status = file_system.CheckWritableFolder(folder); !status.ok()) {
    return Status::IoError("checkpoint '" + path +
                           "' could not be written at the end: " + status.message());
  }
  if (Status status = CheckReplaceableFile(file_system, path); !status.ok()) {
    return status.code() == Status::Code::kInvalidArgument
               ? Status::InvalidArgument("checkpoint " + status.message())
               : Status::IoError("checkpoint '" + path + "': " + status.message());
  }
  // Nothing is there now, or a regular file: an earlier run's checkpoint.
  Result<FileKind> kind = file_system.KindAt(path);
  if (!kind.ok()) return kind.status();
  if (existing == ExistingCheckpoint::kRefuse && *kind == FileKind::kRegular) {
    return Status::FailedPrecondition(
        "checkpoint '" + path +
        "' already exists: give --resume to continue that run, --force to overwrite it, or "
        "another --checkpoint");
  }
  Result<std::vector<std::string>> entries = file_system.ListFolder(folder);
  if (!entries.ok()) return entries.status();
  const std::string name = std::filesystem::path(path).filename().string();
  for (const std::string& entry : *entries) {
    const pid_t writer = TemporaryWriter(entry, name);
    if (writer == 0 || ProcessAlive(writer)) continue;
    const std::string stale = (std::filesystem::path(folder) / entry).string();
    if (Status status = file_system.RemoveFile(stale); !status.ok()) return status;
    if (removed != nullptr) ++*removed;
  }
  return Status::Ok();
}

}  // namespace taxirl
