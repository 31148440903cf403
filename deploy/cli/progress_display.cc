#include "deploy/cli/progress_display.h"

#include <unistd.h>

#include <cstdio>

#include "common/wire/wire_codec.h"
#include "learner/service/stats_wire.h"
#include "learner/training/training_report.h"

namespace taxirl::launcher {
namespace {

// How often the progress line asks the learner for its stats, and how long it waits.
constexpr std::chrono::milliseconds kProgressPeriod{250};
constexpr std::chrono::milliseconds kStatsTimeout{200};
// Without a terminal a progress line is printed this rarely (a log, not an animation).
constexpr std::chrono::seconds kLogProgressPeriod{2};

}  // namespace

ProgressDisplay::ProgressDisplay(const std::string& endpoint, const std::string& run_dir)
    : terminal_(isatty(STDERR_FILENO)),
      run_dir_(run_dir),
      endpoint_(endpoint),
      log_(kLogProgressPeriod, /*burst=*/1) {}

ProgressDisplay::~ProgressDisplay() {
  if (terminal_ && drawn_) std::fprintf(stderr, "\n");
}

void ProgressDisplay::Update() {
  const auto now = Clock::now();
  if (asking_) {
    wire::Envelope envelope;
    while (true) {
      auto frame = asking_->Receive(std::chrono::milliseconds(0));
      if (!frame.ok() || !frame->has_value()) break;
      if (!DecodeEnvelope(**frame, &envelope).ok() || !envelope.has_stats_reply()) continue;
      Draw(envelope.stats_reply());
      asking_.reset();
      return;
    }
    if (now - last_asked_ >= kStatsTimeout) asking_.reset();  // unanswered: leave the line
    return;
  }
  if (now - last_asked_ < kProgressPeriod) return;
  last_asked_ = now;
  auto client = ConnectZmqClient(endpoint_);
  if (!client.ok()) return;
  wire::Envelope envelope;
  envelope.mutable_stats_request();
  if ((*client)->Send(EncodeEnvelope(&envelope)).ok()) asking_ = std::move(*client);
}

void ProgressDisplay::Draw(const wire::StatsReply& stats) {
  TrainingStats progress = StatsFromWire(stats);
  // Nothing to show before the first exact check; the report follows the last one.
  if (progress.evaluations == 0 || progress.finished) return;
  progress.run_dir = run_dir_;
  const std::string line = taxirl::ProgressLine(progress);
  if (terminal_) {
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
    drawn_ = true;
  } else if (log_.Allow(Clock::now())) {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

}  // namespace taxirl::launcher
