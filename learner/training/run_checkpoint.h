// The checkpoint of a training run (common/files/checkpoint.h) as the Trainer writes and
// resumes it: the parameter server's state, the seconds trained so far, and the random
// streams of the in-process actors, each actor's named under its id ("worker-0/...") with
// whose turn is next (kNextActor), so that a resumed in-process run continues bit for bit.
// A distributed run's checkpoint holds no actor state: its workers keep their own.
// Reentrant functions.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/training/actor_state.h"
#include "common/training/train_options.h"
#include "learner/training/parameter_server.h"

namespace taxirl {

// The name of in-process actor k: the id `taxi train` gives worker k ("worker-0").
std::string InProcessActorId(size_t k);

// A run as its checkpoint holds it.
struct SavedRun {
  ParameterServerState state;
  double seconds = 0.0;  // trained so far, over every part
  std::vector<NamedRngState> actor_states;
};

// Reads `path`, which must hold a run of `options`' game, network and algorithm (the
// message names both algorithms otherwise).
Result<SavedRun> LoadRun(const std::string& path, const TrainOptions& options);
// Writes `run` to `path` atomically (SaveCheckpoint).
Status SaveRun(const std::string& path, const TrainOptions& options, SavedRun run);

// Every actor's state under its id, and whose turn is `next_actor`; none without actors.
std::vector<NamedRngState> SaveActors(std::span<ActorState* const> actors, size_t next_actor);
// Restores every actor from `saved` (as SaveActors wrote it into the checkpoint `path`);
// returns whose turn is next. Without any saved state (a distributed run's checkpoint) the
// actors keep their seeds and actor 0 is next; a saved run of other actors is an error.
Result<size_t> RestoreActors(const std::string& path, const std::vector<NamedRngState>& saved,
                             std::span<ActorState* const> actors);

}  // namespace taxirl
