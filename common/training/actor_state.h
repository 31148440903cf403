// ActorState: what a checkpoint keeps of an actor, a learning rule (learning_rule.h) or an
// experience source (experience.h): its random streams and the episodes in progress, so
// that a resumed run makes the pushes an uninterrupted one would.
#pragma once

#include <vector>

#include "common/base/random.h"
#include "common/base/status.h"

namespace taxirl {

class ActorState {
 public:
  virtual ~ActorState() = default;

  virtual std::vector<NamedRngState> SaveState() = 0;
  // Checks before it changes anything: a state that does not fit leaves the actor as it was.
  virtual Status RestoreState(const std::vector<NamedRngState>& state) = 0;
};

}  // namespace taxirl
