#include "learner/training/run_folder.h"

#include <ctime>
#include <filesystem>
#include <set>
#include <sstream>

namespace taxirl {
namespace {

std::string FormatUtc(std::chrono::system_clock::time_point time, const char* format) {
  const std::time_t seconds = std::chrono::system_clock::to_time_t(time);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char buffer[64];
  std::strftime(buffer, sizeof buffer, format, &utc);
  return buffer;
}

}  // namespace

std::string DefaultRunDir(const TrainOptions& options,
                          std::chrono::system_clock::time_point start) {
  return "runs/" + std::string(AlgorithmName(options.algorithm)) + "-" +
         std::string(GameName(options.game.game)) + "-seed" + std::to_string(options.seed) + "-" +
         UtcFolderTime(start);
}

std::string UtcFolderTime(std::chrono::system_clock::time_point time) {
  return FormatUtc(time, "%Y%m%dT%H%M%SZ");
}

std::string UtcTimestamp(std::chrono::system_clock::time_point time) {
  return FormatUtc(time, "%Y-%m-%dT%H:%M:%SZ");
}

Result<std::string> MakeRunDir(const std::string& dir, RunDirUse use) {
  if (dir.empty()) return Status::InvalidArgument("run-dir: required a folder, got nothing");
  std::error_code error;
  const std::filesystem::path path(dir);
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), error);
  if (use == RunDirUse::kExisting) {
    std::filesystem::create_directories(path, error);
    std::error_code checked;
    if (!std::filesystem::is_directory(path, checked)) {
      return Status::IoError("run-dir: cannot make folder " + dir + ": " +
                             (error ? error : checked).message());
    }
    return dir;
  }
  for (int attempt = 1; attempt < 1000; ++attempt) {
    const std::string name = attempt == 1 ? dir : dir + "-" + std::to_string(attempt);
    // create_directory is atomic: of two runs racing for one name, one gets it.
    if (std::filesystem::create_directory(name, error)) return name;
    if (error)
      return Status::IoError("run-dir: cannot make folder " + name + ": " + error.message());
  }
  return Status::IoError("run-dir: every name " + dir + "-N up to 999 is taken");
}

std::string RunConfigText(std::string_view effective) {
  static const std::set<std::string> kNotTraining = {"run-dir", "resume", "json",
                                                     "quiet",   "config", "print-config"};
  std::istringstream in{std::string(effective)};
  std::string line, out;
  while (std::getline(in, line)) {
    const size_t end = line.find_first_of(" =");
    if (kNotTraining.count(line.substr(0, end))) continue;
    out += line + "\n";
  }
  return out;
}

Status WriteTextFile(const std::string& path, std::string_view text, FileSystem& file_system) {
  return WriteFileAtomically(file_system, path, text, FileAccess::kShared);
}

}  // namespace taxirl
