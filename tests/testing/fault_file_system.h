// FaultFileSystem: an in-memory FileSystem (common/files/file_system.h) with fault switches,
// for tests of the code that writes files: a full disk, a failed fsync or rename, a short
// read, an unwritable folder, without setrlimit tricks or a real disk (LevelDB's ErrorEnv
// idea).
//
// Files are a map from path to bytes, each with the FileAccess it was created with; a
// folder exists when it was added with AddFolder or holds a file; a link, a FIFO or a
// device is an entry of that kind only (AddSpecial), which Rename replaces as rename(2)
// would. Not thread-safe: one test thread uses it.
#ifndef TAXIRL_TESTS_TESTING_FAULT_FILE_SYSTEM_H_
#define TAXIRL_TESTS_TESTING_FAULT_FILE_SYSTEM_H_

#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "common/files/file_system.h"

namespace taxirl::testutil {

class FaultFileSystem final : public FileSystem {
 public:
  // The switches; each stays set until the test changes it.
  struct Faults {
    std::optional<uint64_t> capacity_bytes;    // all files together; a write past it: ENOSPC
    bool fail_sync = false;                    // WritableFile::Sync fails (EIO)
    bool fail_rename = false;                  // Rename fails (EIO)
    bool fail_folder_sync = false;             // SyncFolder fails (EIO)
    std::optional<uint64_t> short_read_bytes;  // ReadRegularFile returns at most this many
    std::set<std::string> unwritable_folders;  // CreateNewFile there: EACCES
  };
  Faults faults;

  void AddFolder(const std::string& folder) { folders_.insert(folder); }
  void SetFile(const std::string& path, std::string bytes,
               FileAccess access = FileAccess::kShared) {
    files_[path] = std::move(bytes);
    access_[path] = access;
    folders_.insert(FolderOf(path));
  }
  // Puts a `kind` entry (a link, a FIFO, a device: no regular file, no folder) at `path`.
  void AddSpecial(const std::string& path, FileKind kind) {
    specials_[path] = kind;
    folders_.insert(FolderOf(path));
  }
  const std::map<std::string, std::string>& files() const { return files_; }
  // The link, FIFO and device entries, by path.
  const std::map<std::string, FileKind>& specials() const { return specials_; }
  // How `path` was created; std::nullopt when there is no such file.
  std::optional<FileAccess> access(const std::string& path) const {
    const auto it = access_.find(path);
    if (it == access_.end()) return std::nullopt;
    return it->second;
  }
  // Files synced by WritableFile::Sync or AppendLine, and folders synced, in order.
  const std::vector<std::string>& synced() const { return synced_; }

  Result<std::string> ReadRegularFile(const std::string& path, uint64_t max_bytes) override {
    if (const auto special = specials_.find(path); special != specials_.end()) {
      return Status::InvalidArgument("'" + path + "': required a regular file, got " +
                                     std::string(FileKindName(special->second)));
    }
    const auto file = files_.find(path);
    if (file == files_.end()) {
      return Status::IoError("cannot open '" + path + "': No such file or directory");
    }
    if (file->second.size() > max_bytes) {
      return Status::InvalidArgument("'" + path + "': required at most " +
                                     std::to_string(max_bytes) + " bytes, got " +
                                     std::to_string(file->second.size()));
    }
    std::string bytes = file->second;
    if (faults.short_read_bytes && bytes.size() > *faults.short_read_bytes) {
      bytes.resize(*faults.short_read_bytes);
    }
    return bytes;
  }

  Result<std::unique_ptr<WritableFile>> CreateNewFile(const std::string& path,
                                                      FileAccess access) override {
    const std::string folder = FolderOf(path);
    if (!folders_.contains(folder)) {
      return Status::IoError("cannot create '" + path + "': No such file or directory");
    }
    if (faults.unwritable_folders.contains(folder)) {
      return Status::IoError("cannot create '" + path + "': Permission denied");
    }
    if (files_.contains(path) || specials_.contains(path)) {
      return Status::IoError("cannot create '" + path + "': File exists");
    }
    files_[path];
    access_[path] = access;
    return std::unique_ptr<WritableFile>(std::make_unique<File>(this, path));
  }

  // The line goes in whole or not at all: a full disk leaves the file as it was.
  Status AppendLine(const std::string& path, std::string_view line) override {
    if (line.find('\n') != std::string_view::npos) {
      return Status::InvalidArgument("'" + path + "': required a line without a newline");
    }
    const std::string folder = FolderOf(path);
    if (!files_.contains(path)) {
      if (!folders_.contains(folder)) {
        return Status::IoError("cannot open '" + path + "': No such file or directory");
      }
      if (faults.unwritable_folders.contains(folder)) {
        return Status::IoError("cannot open '" + path + "': Permission denied");
      }
    }
    if (faults.capacity_bytes && UsedBytes() + line.size() + 1 > *faults.capacity_bytes) {
      return Status::IoError("cannot write '" + path + "': No space left on device");
    }
    if (!files_.contains(path)) {
      access_[path] = FileAccess::kShared;
      synced_.push_back(folder);
    }
    files_[path].append(line).push_back('\n');
    if (faults.fail_sync) return Status::IoError("cannot fsync '" + path + "': Input/output error");
    synced_.push_back(path);
    return Status::Ok();
  }

  Status Rename(const std::string& from, const std::string& to) override {
    if (faults.fail_rename) {
      return Status::IoError("cannot rename '" + from + "' to '" + to + "': Input/output error");
    }
    const auto file = files_.find(from);
    if (file == files_.end()) {
      return Status::IoError("cannot rename '" + from + "': No such file or directory");
    }
    std::string bytes = std::move(file->second);
    files_.erase(file);
    specials_.erase(to);
    files_[to] = std::move(bytes);
    access_[to] = access_[from];
    access_.erase(from);
    return Status::Ok();
  }

  Status RemoveFile(const std::string& path) override {
    specials_.erase(path);
    files_.erase(path);
    access_.erase(path);
    return Status::Ok();
  }

  Status SyncFolder(const std::string& folder) override {
    if (faults.fail_folder_sync) {
      return Status::IoError("cannot fsync the folder '" + folder + "': Input/output error");
    }
    synced_.push_back(folder);
    return Status::Ok();
  }

  Result<std::vector<std::string>> ListFolder(const std::string& folder) override {
    if (!folders_.contains(folder)) {
      return Status::IoError("cannot list the folder '" + folder + "': No such file or directory");
    }
    std::vector<std::string> names;
    for (const auto& [path, bytes] : files_) {
      if (FolderOf(path) == folder) names.push_back(path.substr(path.rfind('/') + 1));
    }
    return names;
  }

  Result<FileKind> KindAt(const std::string& path) override {
    if (const auto special = specials_.find(path); special != specials_.end()) {
      return special->second;
    }
    if (files_.contains(path)) return FileKind::kRegular;
    if (folders_.contains(path)) return FileKind::kDirectory;
    return FileKind::kMissing;
  }

  Status CheckWritableFolder(const std::string& folder) override {
    if (!folders_.contains(folder)) {
      return Status::IoError("cannot create files in the folder '" + folder +
                             "': No such file or directory");
    }
    if (faults.unwritable_folders.contains(folder)) {
      return Status::IoError("cannot create files in the folder '" + folder +
                             "': Permission denied");
    }
    return Status::Ok();
  }

 private:
  class File final : public WritableFile {
   public:
    File(FaultFileSystem* owner, std::string path) : owner_(owner), path_(std::move(path)) {}
    Status Append(std::span<const char> bytes) override {
      std::string& content = owner_->files_[path_];
      uint64_t room = bytes.size();
      if (owner_->faults.capacity_bytes) {
        const uint64_t used = owner_->UsedBytes();
        room = used >= *owner_->faults.capacity_bytes ? 0 : *owner_->faults.capacity_bytes - used;
      }
      const size_t taken = static_cast<size_t>(std::min<uint64_t>(room, bytes.size()));
      content.append(bytes.data(), taken);
      if (taken < bytes.size()) {
        return Status::IoError("cannot write '" + path_ + "': No space left on device");
      }
      return Status::Ok();
    }
    Status Sync() override {
      if (owner_->faults.fail_sync) {
        return Status::IoError("cannot fsync '" + path_ + "': Input/output error");
      }
      owner_->synced_.push_back(path_);
      return Status::Ok();
    }
    Status Close() override { return Status::Ok(); }

   private:
    FaultFileSystem* owner_;
    std::string path_;
  };

  uint64_t UsedBytes() const {
    uint64_t used = 0;
    for (const auto& [path, bytes] : files_) used += bytes.size();
    return used;
  }

  std::map<std::string, std::string> files_;
  std::map<std::string, FileAccess> access_;
  std::map<std::string, FileKind> specials_;
  std::set<std::string> folders_;
  std::vector<std::string> synced_;
};

}  // namespace taxirl::testutil

#endif  // TAXIRL_TESTS_TESTING_FAULT_FILE_SYSTEM_H_
