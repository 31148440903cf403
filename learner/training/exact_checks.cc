#include "learner/training/exact_checks.h"

namespace taxirl {

ExactChecks::ExactChecks(const TrainOptions& options, const ExactScorer& scorer, const Clock* clock,
                         Schedule schedule, Where where, Publish publish)
    : masking_(options.masking),
      scorer_(scorer),
      clock_(clock),
      schedule_(schedule),
      where_(where),
      publish_(std::move(publish)),
      net_(std::make_unique<ActorCriticNet>(options.network_shape(), 1)) {}

ExactChecks::~ExactChecks() { Stop(); }

bool ExactChecks::Due(int64_t updates, int64_t updates_at_last, double evaluation_seconds,
                      double live_seconds) const {
  if (InFlight()) return false;
  if (updates_at_last < 0) return updates > 0;
  if (updates - updates_at_last < schedule_.updates_per_check) return false;
  if (schedule_.max_share <= 0) return true;
  return evaluation_seconds <= kAllowanceSeconds + schedule_.max_share * live_seconds;
}

void ExactChecks::Run(Snapshot snapshot) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (where_ == Where::kOwnThread && !quit_) {
      if (!thread_.joinable()) thread_ = std::thread(&ExactChecks::ThreadLoop, this);
      posted_ = std::move(snapshot);
      in_flight_ = true;
      changed_.notify_all();
      return;
    }
  }
  ScoreAndPublish(std::move(snapshot));
}

bool ExactChecks::InFlight() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return in_flight_;
}

void ExactChecks::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    quit_ = true;
    changed_.notify_all();
  }
  // The thread scores what was posted before it returns.
  if (thread_.joinable()) thread_.join();
}

void ExactChecks::ScoreAndPublish(Snapshot snapshot) {
  const Clock::TimePoint begin = clock_->Now();
  net_->mutable_parameters() = snapshot.state.weights;
  const NetworkPolicies policies = ComputePolicies(net_.get(), masking_);
  Scores scores;
  scores.greedy = scorer_.ScoreDeterministic(policies.greedy);
  scores.stochastic = scorer_.ScoreStochastic(policies.probabilities).score;
  scores.seconds =
      snapshot.copy_seconds + std::chrono::duration<double>(clock_->Now() - begin).count();
  publish_(std::move(snapshot), scores);
}

void ExactChecks::ThreadLoop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    changed_.wait(lock, [this] { return posted_.has_value() || quit_; });
    if (!posted_) return;  // told to quit, nothing left to score
    Snapshot snapshot = std::move(*posted_);
    posted_.reset();
    lock.unlock();
    ScoreAndPublish(std::move(snapshot));
    lock.lock();
    in_flight_ = false;
  }
}

}  // namespace taxirl
