#include "common/wire/experience_codec.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"

namespace taxirl {
namespace {

Status Broken(size_t step, const std::string& why) {
  return Status::InvalidArgument("experience push, step " + std::to_string(step) + ": " + why);
}

bool SameReward(float pushed, double model) {
  return std::abs(static_cast<double>(pushed) - model) <= 1e-6 * std::max(1.0, std::abs(model));
}

// Whether (state, action) can lead to `next` with `reward`, not terminal (`next` >= 0), or
// can end the episode with `reward` (`next` < 0).
bool Possible(const GameConfig& game, int state, int action, int next, float reward) {
  OutcomeList outcomes;
  ListOutcomes(game, state, action, &outcomes);
  for (const Outcome& outcome : outcomes) {
    if (outcome.probability <= 0.0 || !SameReward(reward, outcome.reward)) continue;
    if (next < 0 ? outcome.terminal : (!outcome.terminal && outcome.next_state == next)) {
      return true;
    }
  }
  return false;
}

bool IsStartState(int state) {
  static const std::vector<bool> kStart = [] {
    std::vector<bool> start(3 * kClassicStates, false);
    for (int k = 0; k < kNumStartStates; ++k) start[StartState(k)] = true;
    return start;
  }();
  return state >= 0 && state < static_cast<int>(kStart.size()) && kStart[state];
}

// The sizes of every per-step field against the run's batch.
Status CheckSizes(const wire::ExperiencePush& in, const TrainOptions& options) {
  if (in.num_envs() != static_cast<uint32_t>(options.actor_envs) ||
      in.steps() != static_cast<uint32_t>(options.unroll)) {
    return Status::InvalidArgument(
        "experience push: required " + std::to_string(options.actor_envs) + " segments of " +
        std::to_string(options.unroll) + " steps (the run's actor-envs and unroll), got " +
        std::to_string(in.num_envs()) + " of " + std::to_string(in.steps()));
  }
  const size_t n = static_cast<size_t>(options.actor_envs) * options.unroll;
  const size_t sizes[] = {static_cast<size_t>(in.states_size()), in.actions().size(),
                          static_cast<size_t>(in.rewards_size()), in.ends().size(),
                          static_cast<size_t>(in.behaviour_log_probs_size())};
  for (size_t size : sizes) {
    if (size != n) {
      return Status::InvalidArgument("experience push: required " + std::to_string(n) +
                                     " values in every per-step field, got " +
                                     std::to_string(size));
    }
  }
  return Status::Ok();
}

}  // namespace

void EncodeExperience(const ExperienceBatch& batch, wire::ExperiencePush* out) {
  const size_t n = batch.states.size();
  out->set_num_envs(static_cast<uint32_t>(batch.num_envs));
  out->set_steps(static_cast<uint32_t>(batch.steps));
  out->clear_states();
  out->clear_rewards();
  out->clear_behaviour_log_probs();
  out->clear_bootstrap_states();
  out->clear_truncation_states();
  std::string actions(n, '\0'), ends(n, '\0');
  for (size_t i = 0; i < n; ++i) {
    out->add_states(static_cast<uint32_t>(batch.states[i]));
    out->add_rewards(batch.rewards[i]);
    out->add_behaviour_log_probs(batch.behaviour_log_probs[i]);
    actions[i] = static_cast<char>(batch.actions[i]);
    ends[i] = static_cast<char>(batch.ends[i]);
    if (batch.ends[i] == SegmentStepEnd::kTruncated) {
      out->add_truncation_states(static_cast<uint32_t>(batch.next_states[i]));
    }
    if ((i + 1) % batch.steps == 0)
      out->add_bootstrap_states(static_cast<uint32_t>(batch.next_states[i]));
  }
  out->set_actions(std::move(actions));
  out->set_ends(std::move(ends));
  out->mutable_counters()->set_env_steps(batch.env_steps());
  out->mutable_counters()->set_episodes(batch.episodes_finished);
  out->mutable_counters()->set_sum_of_returns(batch.episode_return_sum);
}

namespace {

// The per-step fields of `in` into *out, each checked on its own; *truncations and
// *episodes count the steps that end an episode by the time limit and at all.
Status DecodeSteps(const wire::ExperiencePush& in, const TrainOptions& options,
                   ExperienceBatch* out, int* truncations, int* episodes) {
  const size_t n = out->states.size();
  *truncations = *episodes = 0;
  for (size_t i = 0; i < n; ++i) {
    const uint32_t state = in.states(static_cast<int>(i));
    if (state >= static_cast<uint32_t>(options.game.num_states())) {
      return Broken(i, "state " + std::to_string(state) + " is not one of the game's " +
                           std::to_string(options.game.num_states()));
    }
    const auto action = static_cast<uint8_t>(in.actions()[i]);
    const auto end = static_cast<uint8_t>(in.ends()[i]);
    if (action >= kNumActions) return Broken(i, "action " + std::to_string(action) + " is not 0-5");
    if (!PolicyMask(static_cast<int>(state), options.masking).allows(action)) {
      return Broken(i, "action " + std::to_string(action) + " is not allowed in state " +
                           std::to_string(state));
    }
    if (end > static_cast<uint8_t>(SegmentStepEnd::kTruncated)) {
      return Broken(i, "ending " + std::to_string(end) + " is not 0, 1 or 2");
    }
    const float log_prob = in.behaviour_log_probs(static_cast<int>(i));
    if (!std::isfinite(log_prob) || log_prob > 0.0f) {
      return Broken(i, "the behaviour log-probability must be finite and <= 0, got " +
                           std::to_string(log_prob));
    }
    out->states[i] = static_cast<int>(state);
    out->actions[i] = action;
    out->rewards[i] = in.rewards(static_cast<int>(i));
    out->ends[i] = static_cast<SegmentStepEnd>(end);
    out->behaviour_log_probs[i] = log_prob;
    *truncations += out->ends[i] == SegmentStepEnd::kTruncated;
    *episodes += out->ends[i] != SegmentStepEnd::kContinues;
  }
  return Status::Ok();
}

// Every step's outcome against the game's model, and every episode's start; fills the
// next states.
Status CheckTransitions(const wire::ExperiencePush& in, const GameConfig& game,
                        ExperienceBatch* out) {
  const size_t steps = static_cast<size_t>(out->steps);
  int truncation = 0;
  for (size_t i = 0; i < out->states.size(); ++i) {
    const bool last = (i + 1) % steps == 0;
    const SegmentStepEnd end = out->ends[i];
    int next = -1;  // ends the episode
    if (end == SegmentStepEnd::kTruncated) {
      next = static_cast<int>(in.truncation_states(truncation++));
    } else if (end == SegmentStepEnd::kContinues) {
      next = last ? static_cast<int>(in.bootstrap_states(static_cast<int>(i / steps)))
                  : out->states[i + 1];
    }
    if (!Possible(game, out->states[i], out->actions[i], next, out->rewards[i])) {
      return Broken(
          i, "no outcome of action " + std::to_string(out->actions[i]) + " in state " +
                 std::to_string(out->states[i]) + " gives reward " +
                 std::to_string(out->rewards[i]) +
                 (next < 0 ? " and ends the episode" : " and state " + std::to_string(next)));
    }
    if (end != SegmentStepEnd::kContinues && !last && !IsStartState(out->states[i + 1])) {
      return Broken(i + 1, "an episode starts in state " + std::to_string(out->states[i + 1]) +
                               ", which is not a start state");
    }
    out->next_states[i] = next < 0 ? out->states[i] : next;
  }
  return Status::Ok();
}

}  // namespace

Status DecodeExperience(const wire::ExperiencePush& in, const TrainOptions& options,
                        ExperienceBatch* out) {
  if (Status status = CheckSizes(in, options); !status.ok()) return status;
  if (static_cast<size_t>(in.bootstrap_states_size()) != in.num_envs()) {
    return Status::InvalidArgument("experience push: required one bootstrap state per segment (" +
                                   std::to_string(in.num_envs()) + "), got " +
                                   std::to_string(in.bootstrap_states_size()));
  }
  const size_t n = static_cast<size_t>(in.num_envs()) * in.steps();
  out->num_envs = static_cast<int>(in.num_envs());
  out->steps = static_cast<int>(in.steps());
  for (auto* field : {&out->states, &out->actions, &out->next_states}) field->resize(n);
  out->rewards.resize(n);
  out->ends.resize(n);
  out->behaviour_log_probs.resize(n);
  int truncations = 0, episodes = 0;
  if (Status status = DecodeSteps(in, options, out, &truncations, &episodes); !status.ok()) {
    return status;
  }
  if (in.truncation_states_size() != truncations) {
    return Status::InvalidArgument(
        "experience push: required one truncation state per truncated "
        "step (" +
        std::to_string(truncations) + "), got " + std::to_string(in.truncation_states_size()));
  }
  if (in.counters().episodes() != episodes ||
      in.counters().env_steps() != static_cast<int64_t>(n)) {
    return Status::InvalidArgument("experience push: required counters of " + std::to_string(n) +
                                   " env steps and " + std::to_string(episodes) +
                                   " episodes (the steps that end them), got " +
                                   std::to_string(in.counters().env_steps()) + " and " +
                                   std::to_string(in.counters().episodes()));
  }
  if (Status status = CheckTransitions(in, options.game, out); !status.ok()) return status;
  out->episodes_finished = in.counters().episodes();
  out->episode_return_sum = in.counters().sum_of_returns();
  return Status::Ok();
}

}  // namespace taxirl
