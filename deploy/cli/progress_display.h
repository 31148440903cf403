// The live progress line of `taxi train --workers N`: the launcher asks the learner for
// its stats (a StatsRequest on the learner's own endpoint) at most every 250 ms and draws
// the answer on stderr, over the previous line on a terminal, as a log line every 2 s
// otherwise. A learner that does not answer within 200 ms leaves the line as it was.
// Not thread-safe: one thread calls Update().
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "common/transport.h"
#include "proto/taxirl.pb.h"

namespace taxirl::launcher {

class ProgressDisplay {
 public:
  // Connects to the learner at `endpoint`; when that fails, Update() draws nothing.
  // `run_dir` is named on the line.
  ProgressDisplay(const std::string& endpoint, const std::string& run_dir);
  // Ends a line drawn on a terminal, so the next output starts on its own.
  ~ProgressDisplay();
  ProgressDisplay(const ProgressDisplay&) = delete;
  ProgressDisplay& operator=(const ProgressDisplay&) = delete;

  // Asks and draws when the last question is old enough; returns at once otherwise.
  void Update();

 private:
  using Clock = std::chrono::steady_clock;

  void Draw(const wire::StatsReply& stats);

  bool terminal_;
  std::string run_dir_;
  bool drawn_ = false;
  std::unique_ptr<ClientTransport> client_;
  Clock::time_point last_asked_{};
  Clock::time_point last_logged_{};
};

}  // namespace taxirl::launcher
