// The live progress line of `taxi train --workers N`: the launcher asks the learner for
// its stats (a StatsRequest on the learner's own endpoint) at most every 250 ms and draws
// the answer on stderr, over the previous line on a terminal, as a log line every 2 s
// otherwise. A learner that does not answer within 200 ms leaves the line as it was.
// Update() never waits: it asks, and takes the answer at a later call, so the launcher
// sees at once when the learner exits. Each question has a connection of its own, closed
// with the answer: between questions the launcher holds none, so the learner's drain after
// the stop ends as soon as its workers have gone (LearnerService::Finish).
// Not thread-safe: one thread calls Update().
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "common/base/log_limiter.h"
#include "common/wire/transport.h"
#include "proto/taxirl.pb.h"

namespace taxirl::launcher {

class ProgressDisplay {
 public:
  // Asks the learner at `endpoint`; `run_dir` is named on the line.
  ProgressDisplay(const std::string& endpoint, const std::string& run_dir);
  // Ends a line drawn on a terminal, so the next output starts on its own.
  ~ProgressDisplay();
  ProgressDisplay(const ProgressDisplay&) = delete;
  ProgressDisplay& operator=(const ProgressDisplay&) = delete;

  // Draws the answer to the last question if it has come; asks again when that one is
  // old enough. Returns at once.
  void Update();

 private:
  using Clock = std::chrono::steady_clock;

  void Draw(const wire::StatsReply& stats);

  bool terminal_;
  std::string run_dir_;
  bool drawn_ = false;
  std::string endpoint_;
  std::unique_ptr<ClientTransport> asking_;  // the connection of the question unanswered
  Clock::time_point last_asked_{};
  LogLimiter log_;  // off a terminal: a line at most every kLogProgressPeriod
};

}  // namespace taxirl::launcher
