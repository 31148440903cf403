#include "learner/training/run_checkpoint.h"

#include <spdlog/spdlog.h>

#include <array>

#include "common/files/checkpoint.h"

namespace taxirl {
namespace {

// The checkpoint's name of the in-process turn: the next actor's index in its first word.
constexpr char kNextActor[] = "in-process/next-actor";

}  // namespace

std::string InProcessActorId(size_t k) { return "worker-" + std::to_string(k); }

Result<SavedRun> LoadRun(const std::string& path, const TrainOptions& options) {
  auto checkpoint = LoadCheckpoint(
      path, CheckpointExpectations{.game = options.game, .shape = options.network_shape()});
  if (!checkpoint.ok()) return checkpoint.status();
  if (checkpoint->algorithm != options.algorithm) {
    return Status::InvalidArgument(
        "resume: " + path + " was trained with --algo " +
        std::string(AlgorithmName(checkpoint->algorithm)) + "; required the run's algorithm, " +
        std::string(AlgorithmName(options.algorithm)) + " (give --algo " +
        std::string(AlgorithmName(checkpoint->algorithm)) + " to continue it)");
  }
  SavedRun run;
  run.state.weights = std::move(checkpoint->weights);
  run.state.optimizer_state = std::move(checkpoint->optimizer.state);
  run.state.optimizer_steps = checkpoint->optimizer.steps;
  run.state.version = checkpoint->weight_version;
  const CheckpointCounters& c = checkpoint->counters;
  run.state.counters.env_steps = c.env_steps;
  run.state.counters.episodes = c.episodes;
  run.state.counters.episode_return_sum = c.episode_return_sum;
  run.state.counters.updates = c.updates;
  run.state.counters.rejected_stale = c.rejected_stale;
  run.state.counters.rejected_invalid = c.rejected_invalid;
  run.seconds = c.seconds;
  run.actor_states = std::move(checkpoint->rng_states);
  return run;
}

Status SaveRun(const std::string& path, const TrainOptions& options, SavedRun run) {
  const TrainingCounters& c = run.state.counters;
  const CheckpointCounters counters{c.env_steps,      c.episodes,         c.updates,
                                    c.rejected_stale, c.rejected_invalid, c.episode_return_sum,
                                    run.seconds};
  const Checkpoint checkpoint = MakeCheckpoint(
      options, std::move(run.state.weights), std::move(run.state.optimizer_state),
      run.state.optimizer_steps, run.state.version, counters, std::move(run.actor_states));
  return SaveCheckpoint(checkpoint, path);
}

std::vector<NamedRngState> SaveActors(std::span<ActorState* const> actors, size_t next_actor) {
  std::vector<NamedRngState> named;
  if (!actors.empty()) named.push_back({kNextActor, {next_actor, 0, 0, 0}});
  for (size_t k = 0; k < actors.size(); ++k) {
    for (NamedRngState& state : actors[k]->SaveState()) {
      state.name = InProcessActorId(k) + "/" + state.name;
      named.push_back(std::move(state));
    }
  }
  return named;
}

Result<size_t> RestoreActors(const std::string& path, const std::vector<NamedRngState>& saved,
                             std::span<ActorState* const> actors) {
  if (saved.empty()) {
    spdlog::warn(
        "trainer: the checkpoint holds no state of in-process actors (a distributed run's); "
        "the actors start from their seeds");
    return size_t{0};
  }
  for (size_t k = 0; k < actors.size(); ++k) {
    const std::string prefix = InProcessActorId(k) + "/";
    std::vector<NamedRngState> own;
    for (const NamedRngState& state : saved) {
      if (state.name.rfind(prefix, 0) != 0) continue;
      // xoshiro256** never reaches the all-zero state, and from it draws only zeros.
      if (state.state == std::array<uint64_t, 4>{}) {
        return Status::InvalidArgument("resume: " + path + ": random stream '" + state.name +
                                       "': required a state a generator can be in, got all zeros");
      }
      own.push_back({state.name.substr(prefix.size()), state.state});
    }
    if (own.empty()) {
      return Status::InvalidArgument("resume: " + path + " holds no state of actor " +
                                     InProcessActorId(k) +
                                     "; required as many --workers as the run had");
    }
    if (Status status = actors[k]->RestoreState(own); !status.ok()) return status;
  }
  size_t next = 0;
  for (const NamedRngState& state : saved) {
    if (state.name != kNextActor) continue;
    if (state.state[0] >= actors.size()) {
      return Status::InvalidArgument("resume: " + path + " says actor " +
                                     std::to_string(state.state[0]) + " is next; required one of " +
                                     std::to_string(actors.size()) + " actors");
    }
    next = static_cast<size_t>(state.state[0]);
  }
  return next;
}

}  // namespace taxirl
