// FileSystem: the one seam under the files taxirl writes (LevelDB's Env idea).
//
// Checkpoints, the run folder's config and report, `taxi solve`'s tables and CURVE key
// files are written only through this interface (checkpoints and config files are read
// through it too), so tests can inject failed writes, short reads and full disks with a
// fake (tests/testing/fault_file_system.h) instead of setrlimit tricks. PosixFileSystem()
// is the real one.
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
#include <string_view>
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

// Who may read a file the FileSystem creates. The mode is given at creation (open(2)'s
// mode, which the umask can only narrow), so a file is never readable by others for a
// moment, and the process-wide umask is never changed.
enum class FileAccess {
  kShared,     // 0644: configs, reports, metrics, checkpoints, public keys
  kOwnerOnly,  // 0600: secret keys
};

// What a path names, the last symbolic link not followed (lstat(2)).
enum class FileKind {
  kMissing,  // nothing
  kRegular,
  kDirectory,
  kSymbolicLink,
  kFifo,
  kCharacterDevice,
  kBlockDevice,
  kSocket,
  kOther,  // a kind POSIX does not name
};

// "a regular file", "a FIFO", "nothing", ...: the kind as an error message says it.
std::string_view FileKindName(FileKind kind);

class FileSystem {
 public:
  virtual ~FileSystem() = default;

  // The whole content of `path`, which must be a regular file of at most `max_bytes`.
  // Never blocks on a FIFO and never reads a device: the file is opened non-blocking and
  // checked with fstat before anything is read. IoError when it cannot be opened or read;
  // InvalidArgument for a directory, a FIFO, a device or a file over the limit.
  virtual Result<std::string> ReadRegularFile(const std::string& path, uint64_t max_bytes) = 0;

  // Creates `path`, which must not exist yet (O_EXCL), for writing.
  virtual Result<std::unique_ptr<WritableFile>> CreateNewFile(const std::string& path,
                                                              FileAccess access) = 0;

  // Appends `line` and a newline to `path` (created kShared when missing, its folder entry
  // then made durable) in one write, and fsyncs it: one fsync per line, for logs of rare
  // events such as one line per exact check. The file gains the whole line or, when the
  // write fails part way (ENOSPC, EIO), is cut back to its old length, so a reader never
  // sees half a line. `line` must not hold a newline. One writer per file.
  virtual Status AppendLine(const std::string& path, std::string_view line) = 0;

  // Atomically replaces `to` with `from` (rename(2)), whatever `to` is: callers that must
  // not replace a link, a FIFO or a device check first (CheckReplaceableFile).
  virtual Status Rename(const std::string& from, const std::string& to) = 0;
  // Removes a file; removing a file that does not exist is OK.
  virtual Status RemoveFile(const std::string& path) = 0;
  // Makes the folder's entries durable (fsync of the folder).
  virtual Status SyncFolder(const std::string& folder) = 0;
  // The names (not paths) of the entries of `folder`.
  virtual Result<std::vector<std::string>> ListFolder(const std::string& folder) = 0;
  // What `path` names; IoError when the system cannot say (e.g. EACCES on its folder).
  virtual Result<FileKind> KindAt(const std::string& path) = 0;
  // OK when a new file can be created in `folder` (it is tried: a probe file is created
  // and removed, as permission bits alone do not say, e.g. for root or a read-only mount).
  virtual Status CheckWritableFolder(const std::string& folder) = 0;
};

// The real file system (POSIX calls). Lives for the whole program.
FileSystem& PosixFileSystem();

// The infix of the temporary files WriteFileAtomically writes, `<path>.tmp.<pid>.<n>`:
// unique within the process and across processes, and the pid lets a later run tell a
// dead writer's leftovers from a live writer's file.
inline constexpr std::string_view kTemporaryInfix = ".tmp.";

// OK when `path` names nothing or a regular file: all that a program may replace with a file
// of its own. InvalidArgument "'<path>': required a regular file, got a FIFO" for anything
// else, a symbolic link included (a rename would replace the link, and a tool writing
// through it would write the file it names); IoError when the system cannot say.
Status CheckReplaceableFile(FileSystem& file_system, const std::string& path);

// Replaces `path` with `bytes` atomically and durably: a new temporary file in the same
// folder, written, fsync-ed and closed, renamed over `path`, then the folder fsync-ed.
// Readers see the old file or the new one, never a mixture; a replaced file takes
// `access`, whatever the old one had. Only nothing or a regular file is ever replaced
// (CheckReplaceableFile, just before the rename): InvalidArgument "'<path>' not written:
// required a regular file, got a FIFO" otherwise. IoError "'<path>' not written: ..." when
// another step up to the rename fails; either way `path` is as it was and the temporary
// file is removed. IoError "'<path>' written but not durable: ..." when only the folder's
// fsync fails.
Status WriteFileAtomically(FileSystem& file_system, const std::string& path, std::string_view bytes,
                           FileAccess access);

// The folder that holds `path` ("." for a bare file name).
std::string FolderOf(const std::string& path);

}  // namespace taxirl
