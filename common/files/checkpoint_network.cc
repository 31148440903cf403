#include "common/files/checkpoint_network.h"

#include <span>

namespace taxirl {

std::unique_ptr<ActorCriticNet> NetworkFromCheckpoint(const Checkpoint& checkpoint) {
  auto net = std::make_unique<ActorCriticNet>(checkpoint.shape, 1);
  net->SetParameters(std::span<const float>(checkpoint.weights.data(),
                                            static_cast<size_t>(checkpoint.weights.size())));
  return net;
}

}  // namespace taxirl
