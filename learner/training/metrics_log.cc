#include "learner/training/metrics_log.h"

#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstring>

#include "common/base/json_text.h"

namespace taxirl {

Status MetricsLog::Open(const std::string& path, MetricsFile mode) {
  path_ = path;
  file_.open(path, mode == MetricsFile::kAppend ? std::ios::app : std::ios::trunc);
  if (!file_) return Status::IoError("metrics: cannot open " + path + " for writing");
  return Status::Ok();
}

void MetricsLog::Write(const nlohmann::ordered_json& line) {
  std::string text = JsonText(line);
  if (file_.is_open() && !failed_) {
    file_ << text << "\n";
    file_.flush();
    if (!file_) {
      failed_ = true;
      const std::string error = "metrics: writing " + path_ + " failed (" + std::strerror(errno) +
                                "); the run goes on without its metrics file";
      spdlog::error(fmt::runtime("trainer: {}"), error);
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = error;
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  history_.push_back(std::move(text));
}

std::vector<std::string> MetricsLog::History() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return history_;
}

std::string MetricsLog::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

}  // namespace taxirl
