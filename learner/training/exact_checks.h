// ExactChecks: the exact checks of a training run (SPEC 4): when one is due, and where it
// runs. A check scores a snapshot of the parameter server's state, the greedy policy's
// exact score and the stochastic policy's, with a network of its own, and hands the
// scores to `publish` (the trainer's stats, metrics line and progress line).
//
// In-process a check runs on the owner thread, so that a seed gives the same run
// (Where::kOwnerThread). The service scores it on a thread of its own, one check at a
// time, so that updates go on meanwhile (Where::kOwnThread): the thread starts with the
// first check, and Stop() waits for the one in flight and makes later checks run on the
// owner thread.
//
// Thread safety: Due(), Run() and Stop() from the owner thread; InFlight() from any
// thread. `publish` runs on the check thread or on the owner's, never twice at once.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "common/base/clock.h"
#include "common/net/actor_critic_net.h"
#include "common/training/train_options.h"
#include "learner/tabular/exact_score.h"
#include "learner/training/check_window.h"
#include "learner/training/parameter_server.h"

namespace taxirl {

class ExactChecks {
 public:
  enum class Where { kOwnerThread, kOwnThread };

  // When checks are due: every `updates_per_check` updates (the first once an update was
  // applied), and, when max_share > 0, only while the checks have taken at most that share
  // of the run's time beyond a first kAllowanceSeconds.
  struct Schedule {
    int64_t updates_per_check = 1;
    double max_share = 0.0;
  };
  static constexpr double kAllowanceSeconds = 0.02;

  // What a check scores: the server's state at one moment, and the window of updates
  // before it.
  struct Snapshot {
    ParameterServerState state;
    double learning_rate = 0.0;
    Clock::TimePoint taken;
    double copy_seconds = 0.0;  // what taking it cost the owner thread
    CheckWindow::Means window;
  };
  struct Scores {
    PolicyScore greedy;
    double stochastic = 0.0;
    double seconds = 0.0;  // the check's cost: the copy and the scoring
  };
  using Publish = std::function<void(Snapshot snapshot, const Scores& scores)>;

  // `scorer` and `clock` must outlive this.
  ExactChecks(const TrainOptions& options, const ExactScorer& scorer, const Clock* clock,
              Schedule schedule, Where where, Publish publish);
  ~ExactChecks();  // Stop()
  ExactChecks(const ExactChecks&) = delete;
  ExactChecks& operator=(const ExactChecks&) = delete;

  // Whether a check is due: none in flight, and the schedule allows one with `updates`
  // applied, `updates_at_last` at the last check (-1: none yet), `evaluation_seconds`
  // spent in checks so far and `live_seconds` of training.
  bool Due(int64_t updates, int64_t updates_at_last, double evaluation_seconds,
           double live_seconds) const;
  // Scores `snapshot` and publishes it, here or on the check thread.
  void Run(Snapshot snapshot);
  bool InFlight() const;
  // Returns once no check is in flight; checks after it run on the owner thread.
  void Stop();

 private:
  void ScoreAndPublish(Snapshot snapshot);
  void ThreadLoop();

  const Masking masking_;
  const ExactScorer& scorer_;
  const Clock* clock_;
  const Schedule schedule_;
  const Where where_;
  Publish publish_;
  std::unique_ptr<ActorCriticNet> net_;  // the check thread's while a check is in flight

  std::thread thread_;
  mutable std::mutex mutex_;  // guards the four below
  std::condition_variable changed_;
  std::optional<Snapshot> posted_;
  bool in_flight_ = false;
  bool quit_ = false;
};

}  // namespace taxirl
