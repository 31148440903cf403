// FileSystem: the one seam under the file I/O of checkpoints (LevelDB's Env idea).
//
// The checkpoint code reads and writes files only through this interface, so tests can
// inject failed writes, short reads and full disks with a fake (tests/testing/
// fault_file_system.h) instead of setrlimit tricks. PosixFileSystem() is the real one.
//
// Every method returns a Status whose message names the path and what the system said; no
// method throws. PosixFileSystem() waits up to 2 s for a file descriptor when the process
// has none free (EMFILE, ENFILE) before it reports the failure. Thread safety: PosixFileSystem() is
// safe to use from any thread; a fake is as safe as it says.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace taxirl {

// A file being written. Close() must be called (and checked) before the file is renamed;
// destroying an unclosed file closes it silently.
class WritableFile {
 public:
  virtual ~WritableFile() = default;
  // Appends all of `bytes` (retrying short writes); IoError on failure (ENOSPC, EIO, ...).
  virtual Status Append(std::span<const char> bytes) = 0;
  // Makes the written bytes durable (fsync).
  virtual Status Sync() = 0;
  virtual Status Close() = 0;
};

class FileSystem {
 public:
  virtual ~FileSystem() = default;

  // The whole content of `path`, which must be a regular file of at most `max_bytes`.
  // Never blocks on a FIFO and never reads a device: the file is opened non-blocking and
  // checked with fstat before anything is read. IoError when it cannot be opened or read;
  // InvalidArgument for a directory, a FIFO, a device or a file over the limit.
  virtual Result<std::string> ReadRegularFile(const std::string& path, uint64_t max_bytes) = 0;

  // Creates `path`, which must not exist yet (O_EXCL), for writing.
  virtual Result<std::unique_ptr<WritableFile>> CreateNewFile(const std::string& path) = 0;

  // Atomically replaces `to` with `from` (rename(2)).
  virtual Status Rename(const std::string& from, const std::string& to) = 0;
  // Removes a file; removing a file that does not exist is OK.
  virtual Status RemoveFile(const std::string& path) = 0;
  // Makes the folder's entries durable (fsync of the folder).
  virtual Status SyncFolder(const std::string& folder) = 0;
  // The names (not paths) of the entries of `folder`.
  virtual Result<std::vector<std::string>> ListFolder(const std::string& folder) = 0;
  // True when something (of any kind) exists at `path`.
  virtual bool Exists(const std::string& path) = 0;
  // OK when a new file can be created in `folder` (it is tried: a probe file is created
  // and removed, as permission bits alone do not say, e.g. for root or a read-only mount).
  virtual Status CheckWritableFolder(const std::string& folder) = 0;
};

// The real file system (POSIX calls). Lives for the whole program.
FileSystem& PosixFileSystem();

// The folder that holds `path` ("." for a bare file name).
std::string FolderOf(const std::string& path);

}  // namespace taxirl
