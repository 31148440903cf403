// The network a checkpoint holds, ready to act (`taxi eval`, `taxi watch`): its shape and
// weights, one column, so that every state is computed alone as the agent acts (a
// batched product may round the last bits differently). Reentrant.
#pragma once

#include <memory>

#include "common/files/checkpoint.h"
#include "common/net/actor_critic_net.h"

namespace taxirl {

// `checkpoint` must have passed LoadCheckpoint's checks (weights of its shape).
std::unique_ptr<ActorCriticNet> NetworkFromCheckpoint(const Checkpoint& checkpoint);

}  // namespace taxirl
