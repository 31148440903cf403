#include "common/files/file_system.h"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <thread>

namespace taxirl {
namespace {

std::string ErrnoText(int error) { return std::strerror(error); }

Status Errno(const std::string& what, const std::string& path, int error) {
  return Status::IoError(what + " '" + path + "': " + ErrnoText(error));
}

// open(2), waiting out a shortage of file descriptors (EMFILE, ENFILE) for at most
// kDescriptorWait. A burst of connections can take the learner's reserve for a moment
// before its connection guard closes them; a checkpoint must not fail in that moment.
constexpr std::chrono::milliseconds kDescriptorWait{2000};

int OpenWaitingForDescriptors(const char* path, int flags, mode_t mode = 0) {
  const auto give_up = std::chrono::steady_clock::now() + kDescriptorWait;
  std::chrono::milliseconds pause{1};
  while (true) {
    const int fd = ::open(path, flags, mode);
    if (fd >= 0) return fd;
    if (errno == EINTR) continue;
    if ((errno != EMFILE && errno != ENFILE) || std::chrono::steady_clock::now() >= give_up) {
      return -1;
    }
    std::this_thread::sleep_for(pause);
    pause = std::min(pause * 2, std::chrono::milliseconds(64));
  }
}

FileKind KindOf(mode_t mode) {
  if (S_ISREG(mode)) return FileKind::kRegular;
  if (S_ISDIR(mode)) return FileKind::kDirectory;
  if (S_ISLNK(mode)) return FileKind::kSymbolicLink;
  if (S_ISFIFO(mode)) return FileKind::kFifo;
  if (S_ISCHR(mode)) return FileKind::kCharacterDevice;
  if (S_ISBLK(mode)) return FileKind::kBlockDevice;
  if (S_ISSOCK(mode)) return FileKind::kSocket;
  return FileKind::kOther;
}

// Why a file may not take the place of what is there now; empty when it may.
std::string WhyNotReplaceable(FileKind kind) {
  if (kind == FileKind::kMissing || kind == FileKind::kRegular) return "";
  return "required a regular file, got " + std::string(FileKindName(kind));
}

mode_t ModeOf(FileAccess access) { return access == FileAccess::kOwnerOnly ? 0600 : 0644; }

// Appends `line` and a newline to `fd` (opened O_APPEND) and fsyncs it. A write that fails
// part way is cut back off, so that the file holds whole lines only.
Status AppendWholeLine(int fd, const std::string& path, std::string_view line) {
  struct stat info {};
  if (::fstat(fd, &info) != 0) return Errno("cannot stat", path, errno);
  std::string bytes;
  bytes.reserve(line.size() + 1);
  bytes.append(line);
  bytes.push_back('\n');
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const Status failed = Errno("cannot write", path, errno);
      if (written > 0 && ::ftruncate(fd, info.st_size) != 0) {
        return Status::IoError(failed.message() +
                               "; cannot cut the partial line off: " + ErrnoText(errno));
      }
      return failed;
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) return Errno("cannot fsync", path, errno);
  return Status::Ok();
}

class PosixWritableFile final : public WritableFile {
 public:
  PosixWritableFile(std::string path, int fd) : path_(std::move(path)), fd_(fd) {}
  ~PosixWritableFile() override {
    if (fd_ >= 0) ::close(fd_);
  }

  Status Append(std::span<const char> bytes) override {
    size_t written = 0;
    while (written < bytes.size()) {
      const ssize_t n = ::write(fd_, bytes.data() + written, bytes.size() - written);
      if (n < 0) {
        if (errno == EINTR) continue;
        return Errno("cannot write", path_, errno);
      }
      written += static_cast<size_t>(n);
    }
    return Status::Ok();
  }

  Status Sync() override {
    if (::fsync(fd_) != 0) return Errno("cannot fsync", path_, errno);
    return Status::Ok();
  }

  Status Close() override {
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) return Errno("cannot close", path_, errno);
    return Status::Ok();
  }

 private:
  std::string path_;
  int fd_;
};

class Posix final : public FileSystem {
 public:
  Result<std::string> ReadRegularFile(const std::string& path, uint64_t max_bytes) override {
    // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer forever.
    const int fd = OpenWaitingForDescriptors(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return Errno("cannot open", path, errno);
    struct stat info {};
    if (::fstat(fd, &info) != 0) {
      const int error = errno;
      ::close(fd);
      return Errno("cannot stat", path, error);
    }
    if (!S_ISREG(info.st_mode)) {
      ::close(fd);
      return Status::InvalidArgument("'" + path + "': required a regular file, got " +
                                     std::string(FileKindName(KindOf(info.st_mode))));
    }
    const uint64_t size = static_cast<uint64_t>(info.st_size);
    if (size > max_bytes) {
      ::close(fd);
      return Status::InvalidArgument("'" + path + "': required at most " +
                                     std::to_string(max_bytes) + " bytes, got " +
                                     std::to_string(size));
    }
    // Read at most one byte past the limit: a file that grows while it is read is caught
    // without reading it all.
    std::string bytes;
    bytes.resize(static_cast<size_t>(size));
    size_t filled = 0;
    while (true) {
      if (filled == bytes.size()) {
        if (bytes.size() > max_bytes) break;
        bytes.resize(bytes.size() + 1);
      }
      const ssize_t n = ::read(fd, bytes.data() + filled, bytes.size() - filled);
      if (n < 0) {
        if (errno == EINTR) continue;
        const int error = errno;
        ::close(fd);
        return Errno("cannot read", path, error);
      }
      if (n == 0) break;
      filled += static_cast<size_t>(n);
    }
    ::close(fd);
    bytes.resize(filled);
    if (bytes.size() > max_bytes) {
      return Status::InvalidArgument("'" + path + "': required at most " +
                                     std::to_string(max_bytes) +
                                     " bytes, got more (it grew while being read)");
    }
    return bytes;
  }

  Result<std::unique_ptr<WritableFile>> CreateNewFile(const std::string& path,
                                                      FileAccess access) override {
    const int fd = OpenWaitingForDescriptors(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC,
                                             ModeOf(access));
    if (fd < 0) return Errno("cannot create", path, errno);
    return std::unique_ptr<WritableFile>(std::make_unique<PosixWritableFile>(path, fd));
  }

  Status AppendLine(const std::string& path, std::string_view line) override {
    if (line.find('\n') != std::string_view::npos) {
      return Status::InvalidArgument("'" + path + "': required a line without a newline, got " +
                                     std::to_string(line.size()) + " bytes with one");
    }
    constexpr int kAppend = O_WRONLY | O_APPEND | O_CLOEXEC;
    int fd = OpenWaitingForDescriptors(path.c_str(), kAppend);
    bool created = false;
    if (fd < 0 && errno == ENOENT) {
      // O_EXCL tells whether this call made the file, whose folder entry then needs an fsync.
      fd = OpenWaitingForDescriptors(path.c_str(), kAppend | O_CREAT | O_EXCL,
                                     ModeOf(FileAccess::kShared));
      created = fd >= 0;
      if (fd < 0 && errno == EEXIST) fd = OpenWaitingForDescriptors(path.c_str(), kAppend);
    }
    if (fd < 0) return Errno("cannot open", path, errno);
    Status status = AppendWholeLine(fd, path, line);
    if (::close(fd) != 0 && status.ok()) status = Errno("cannot close", path, errno);
    if (status.ok() && created) status = SyncFolder(FolderOf(path));
    return status;
  }

  Status Rename(const std::string& from, const std::string& to) override {
    if (::rename(from.c_str(), to.c_str()) != 0) {
      return Status::IoError("cannot rename '" + from + "' to '" + to + "': " + ErrnoText(errno));
    }
    return Status::Ok();
  }

  Status RemoveFile(const std::string& path) override {
    if (::unlink(path.c_str()) != 0 && errno != ENOENT) {
      return Errno("cannot remove", path, errno);
    }
    return Status::Ok();
  }

  Status SyncFolder(const std::string& folder) override {
    const int fd = OpenWaitingForDescriptors(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return Errno("cannot open the folder", folder, errno);
    const int result = ::fsync(fd);
    const int error = errno;
    ::close(fd);
    if (result != 0) return Errno("cannot fsync the folder", folder, error);
    return Status::Ok();
  }

  Result<std::vector<std::string>> ListFolder(const std::string& folder) override {
    const int fd = OpenWaitingForDescriptors(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    DIR* dir = fd < 0 ? nullptr : ::fdopendir(fd);
    if (dir == nullptr) {
      const int error = errno;
      if (fd >= 0) ::close(fd);
      return Errno("cannot list the folder", folder, error);
    }
    std::vector<std::string> names;
    while (const dirent* entry = ::readdir(dir)) {
      const std::string name = entry->d_name;
      if (name != "." && name != "..") names.push_back(name);
    }
    ::closedir(dir);
    return names;
  }

  Result<FileKind> KindAt(const std::string& path) override {
    struct stat info {};
    if (::lstat(path.c_str(), &info) == 0) return KindOf(info.st_mode);
    if (errno == ENOENT) return FileKind::kMissing;
    return Errno("cannot stat", path, errno);
  }

  Status CheckWritableFolder(const std::string& folder) override {
    static std::atomic<uint64_t> counter{0};
    const std::string probe =
        (std::filesystem::path(folder) /
         (".taxirl-write-probe." + std::to_string(::getpid()) + "." + std::to_string(counter++)))
            .string();
    const int fd =
        OpenWaitingForDescriptors(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) return Errno("cannot create files in the folder", folder, errno);
    ::close(fd);
    ::unlink(probe.c_str());
    return Status::Ok();
  }
};

}  // namespace

std::string_view FileKindName(FileKind kind) {
  switch (kind) {
    case FileKind::kMissing:
      return "nothing";
    case FileKind::kRegular:
      return "a regular file";
    case FileKind::kDirectory:
      return "a directory";
    case FileKind::kSymbolicLink:
      return "a symbolic link";
    case FileKind::kFifo:
      return "a FIFO";
    case FileKind::kCharacterDevice:
      return "a character device";
    case FileKind::kBlockDevice:
      return "a block device";
    case FileKind::kSocket:
      return "a socket";
    case FileKind::kOther:
      break;
  }
  return "not a regular file";
}

Status CheckReplaceableFile(FileSystem& file_system, const std::string& path) {
  Result<FileKind> kind = file_system.KindAt(path);
  if (!kind.ok()) return kind.status();
  if (std::string why = WhyNotReplaceable(*kind); !why.empty()) {
    return Status::InvalidArgument("'" + path + "': " + why);
  }
  return Status::Ok();
}

Status WriteFileAtomically(FileSystem& file_system, const std::string& path, std::string_view bytes,
                           FileAccess access) {
  static std::atomic<uint64_t> counter{0};
  const std::string temporary = path + std::string(kTemporaryInfix) + std::to_string(::getpid()) +
                                "." + std::to_string(counter++);
  auto not_written = [&](const Status& status) {
    return Status::IoError("'" + path + "' not written: " + status.message());
  };
  Result<std::unique_ptr<WritableFile>> file = file_system.CreateNewFile(temporary, access);
  if (!file.ok()) return not_written(file.status());
  // On any failure after the temporary file exists it is removed: `path` stays as it was.
  auto fail = [&](const Status& status) {
    (void)file_system.RemoveFile(temporary);  // best effort: the error reported is `status`
    return not_written(status);
  };
  if (Status status = (*file)->Append(bytes); !status.ok()) return fail(status);
  if (Status status = (*file)->Sync(); !status.ok()) return fail(status);
  if (Status status = (*file)->Close(); !status.ok()) return fail(status);
  // Checked last, so that nothing put there while the file was written is replaced either.
  Result<FileKind> kind = file_system.KindAt(path);
  if (!kind.ok()) return fail(kind.status());
  if (std::string why = WhyNotReplaceable(*kind); !why.empty()) {
    (void)file_system.RemoveFile(temporary);  // best effort: the error reported is the refusal
    return Status::InvalidArgument("'" + path + "' not written: " + why);
  }
  if (Status status = file_system.Rename(temporary, path); !status.ok()) return fail(status);
  // The rename is durable only once the folder's entry is on disk.
  if (Status status = file_system.SyncFolder(FolderOf(path)); !status.ok()) {
    return Status::IoError("'" + path + "' written but not durable: " + status.message());
  }
  return Status::Ok();
}

FileSystem& PosixFileSystem() {
  static Posix* const file_system = new Posix();
  return *file_system;
}

std::string FolderOf(const std::string& path) {
  const std::filesystem::path folder = std::filesystem::path(path).parent_path();
  return folder.empty() ? std::string(".") : folder.string();
}

}  // namespace taxirl
