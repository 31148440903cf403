// MetricsLog: a run's metrics.jsonl (SPEC 7: a header line, then one line per exact check,
// as learner/training/training_report.h words them) and the history of every line
// written, which the dashboard reads. A write that fails (a full disk) must not cut the
// file without a word: it is said once and kept as error(); the training matters more
// than its log, so the run goes on without the file, and the history keeps every line.
//
// Thread safety: Open() and Write() from one thread at a time (the trainer's owner, or
// its check thread while a check is in flight); History() and error() from any thread.
#pragma once

#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace taxirl {

enum class MetricsFile { kTruncate, kAppend };

class MetricsLog {
 public:
  // Without Open(), lines go to the history only.
  Status Open(const std::string& path, MetricsFile mode);
  void Write(const nlohmann::ordered_json& line);

  // Every line written so far, as JSON text without the newline.
  std::vector<std::string> History() const;
  // Why the file stopped being written; empty while it is.
  std::string error() const;

 private:
  std::ofstream file_;
  std::string path_;
  bool failed_ = false;
  mutable std::mutex mutex_;  // guards the two below
  std::vector<std::string> history_;
  std::string error_;
};

}  // namespace taxirl
