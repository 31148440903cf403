// Model-free policy evaluation from Taxi World samples (SPEC 5): direct evaluation (the
// average observed discounted return from each state, every visit counted) and TD(0)
//   V(s) <- (1 - alpha) V(s) + alpha [r + gamma V(s')],   V(terminal) = 0.
// Truncation is not termination: the return of a truncated episode is completed with the
// current estimate of its last state (direct evaluation), and the TD update bootstraps from
// it. Both learn only from the simulator; the model is used only to judge them afterwards
// (ErrorAgainst).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/base/random.h"
#include "common/base/status.h"
#include "common/game/action_choice.h"
#include "common/game/taxi_world.h"
#include "learner/tabular/schedule.h"

namespace taxirl {

struct DirectEvaluationOptions {
  // Discount, in (0, 1]; with 1 the policy must end every episode (checked by the caller,
  // who has the model).
  double gamma = 0.99;
  // Episodes to average over; >= 1.
  int64_t episodes = 20'000;
  // Seeds the game and the policy's draws.
  uint64_t seed = 1;

  Status Validate() const;
};

struct TdEvaluationOptions {
  // Discount, in (0, 1]; as for direct evaluation.
  double gamma = 0.99;
  // Step size in (0, 1]; its progress is env steps / max_steps. A decay to a small final
  // value is what makes the estimate converge rather than hover.
  Schedule alpha = {Schedule::Kind::kLinear, 0.2, 0.002, 1.0};
  // Budget of environment steps; >= 1.
  int64_t max_steps = 2'000'000;
  // Seeds the game and the policy's draws.
  uint64_t seed = 1;

  Status Validate() const;
};

struct SampledEvaluationResult {
  std::vector<double> values;   // num_states; 0 where never visited
  std::vector<int64_t> visits;  // per state
  int64_t env_steps = 0;
  int64_t episodes = 0;
  double seconds = 0.0;
};

// `policy`: row-major num_states x kNumActions probabilities. `start_states`: where episodes
// begin, uniformly (exploring starts, so every state gets an estimate); empty means the
// game's own start distribution.
Result<SampledEvaluationResult> RunDirectEvaluation(const GameConfig& game,
                                                    std::span<const double> policy,
                                                    std::span<const int> start_states,
                                                    const DirectEvaluationOptions& options);
Result<SampledEvaluationResult> RunTdEvaluation(const GameConfig& game,
                                                std::span<const double> policy,
                                                std::span<const int> start_states,
                                                const TdEvaluationOptions& options);

// Starts an episode of `world` where both evaluators start theirs: after a Reset (which
// advances the world's own stream), at a state drawn uniformly from `start_states` with
// `draws`, or where the Reset put it when `start_states` is empty. The state it starts in.
int BeginEvaluationEpisode(std::span<const int> start_states, TaxiWorld* world, Rng* draws);

// How far an estimate is from the exact values, over the states it visited.
struct EvaluationError {
  double max_abs = 0.0;
  double mean_abs = 0.0;
  int visited_states = 0;
};
EvaluationError ErrorAgainst(const SampledEvaluationResult& estimate,
                             std::span<const double> exact_values);

}  // namespace taxirl
