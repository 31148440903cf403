// StopRules: when a training run stops, and why. In order:
//   - "solved": the last exact check found the greedy policy solved (SPEC 4), and the run
//     stops when solved;
//   - "max-steps": the env steps reached TrainOptions::max_steps (> 0);
//   - "max-seconds": the run's seconds reached TrainOptions::max_seconds (> 0);
//   - kCannotLearn (SPEC 7: a non-zero exit): `refusals` gradients in a row were refused,
//     and none was applied for `seconds` (0: the count alone). 200 refusals in a row never
//     happen to a run that learns (a stale push means others were applied); in-process,
//     where every refusal is the run's own, the count alone decides. The service adds the
//     seconds, so that a hostile peer's refused flood between two real updates cannot stop
//     the run.
// Not thread-safe: the trainer's owner thread. Time comes from the caller.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "common/base/clock.h"
#include "common/training/train_options.h"

namespace taxirl {

// The stop reason of a run that cannot learn (every gradient refused).
inline constexpr char kCannotLearn[] = "cannot-learn";

class StopRules {
 public:
  struct CannotLearn {
    int64_t refusals = 200;
    double seconds = 0.0;
  };

  StopRules(const TrainOptions& options, CannotLearn cannot_learn)
      : options_(options), cannot_learn_(cannot_learn) {}

  // The run's clock started at `now`: until a gradient is applied, the cannot-learn
  // seconds count from here. Later calls do nothing.
  void Started(Clock::TimePoint now);
  // A gradient was applied at `now`, or refused (`reason`: why).
  void Applied(Clock::TimePoint now);
  void Refused(std::string_view reason);
  // Gradients refused since the last one applied.
  int64_t refused_in_a_row() const { return refused_in_a_row_; }

  // Where the run is, as the rules read it.
  struct Progress {
    bool solved = false;  // the last exact check found it solved
    int64_t env_steps = 0;
    std::optional<double> seconds;  // trained so far; none before the run's clock started
  };
  // The first rule that holds at `now`, or "" when none does; for kCannotLearn *detail says
  // what was refused and the likely causes.
  std::string Check(const Progress& progress, Clock::TimePoint now, std::string* detail) const;

 private:
  bool CannotLearnHolds(Clock::TimePoint now, std::string* detail) const;

  const TrainOptions& options_;  // the trainer's, which outlives this
  CannotLearn cannot_learn_;
  int64_t refused_in_a_row_ = 0;
  std::string last_refusal_;
  std::optional<Clock::TimePoint> last_applied_;  // or when the run started
};

}  // namespace taxirl
