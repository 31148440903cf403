#include "learner/tabular/td_control.h"

#include <chrono>
#include <limits>
#include <string>

#include "learner/tabular/option_checks.h"

namespace taxirl {
namespace {

int64_t NowNanoseconds() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

Status TdControlOptions::Validate() const {
  if (Status s = CheckGamma(gamma); !s.ok()) return s;
  if (Status s = CheckStepSize("alpha", alpha); !s.ok()) return s;
  if (Status s = epsilon.Validate("epsilon", 0.0, 1.0); !s.ok()) return s;
  if (Status s = CheckAtLeast("max steps", max_steps, 1); !s.ok()) return s;
  if (Status s = CheckAtLeast("check interval", check_interval, 1); !s.ok()) return s;
  return Status::Ok();
}

ControlProgress::ControlProgress(const ExactScorer& scorer, const TdControlOptions& options,
                                 TdControlResult* result)
    : scorer_(scorer),
      options_(options),
      result_(result),
      start_ns_(NowNanoseconds()),
      policy_(scorer.model().num_states, 0) {
  result_->best_gap = std::numeric_limits<double>::infinity();
}

double ControlProgress::Elapsed() const { return (NowNanoseconds() - start_ns_) * 1e-9; }

bool ControlProgress::Check(int64_t env_steps) {
  for (size_t s = 0; s < policy_.size(); ++s)
    policy_[s] = GreedyAction(&result_->q[s * kNumActions]);
  const PolicyScore score = scorer_.ScoreDeterministic(policy_);
  ++result_->checks;
  result_->best_gap = std::min(result_->best_gap, score.gap);
  if (score.solved && !result_->solved) {
    result_->solved = true;
    result_->steps_to_solve = env_steps;
    result_->seconds_to_solve = Elapsed();
  }
  return result_->solved && options_.stop_when_solved;
}

void ControlProgress::Finish(int64_t env_steps) {
  result_->env_steps = env_steps;
  for (size_t s = 0; s < policy_.size(); ++s)
    policy_[s] = GreedyAction(&result_->q[s * kNumActions]);
  result_->policy = policy_;
  result_->final_score = scorer_.ScoreDeterministic(policy_);
  result_->best_gap = std::min(result_->best_gap, result_->final_score.gap);
  if (result_->final_score.solved && !result_->solved) {
    result_->solved = true;
    result_->steps_to_solve = env_steps;
    result_->seconds_to_solve = Elapsed();
  }
  result_->seconds = Elapsed();
}

}  // namespace taxirl
