#include "learner/presentation/policy_grid.h"

#include <span>

#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"

namespace taxirl {

std::string PolicyGrid(const TrainOptions& options, const Eigen::VectorXf& weights) {
  const NetworkShape shape = options.network_shape();
  ActorCriticNet net(shape, 1);
  net.SetParameters(std::span<const float>(weights.data(), weights.size()));
  const NetworkPolicies policies = ComputePolicies(&net, options.masking);
  constexpr int kFrom = 0, kTo = 3;  // R to B: the longest trip on the map
  std::string out =
      "greedy policy (v ^ > < move, P pickup, D dropoff), passenger R -> B:\n"
      "  waiting at R      aboard\n";
  for (int line = 0; line < static_cast<int>(kMap.size()); ++line) {
    out += "  ";
    for (int passenger : {kFrom, kInTaxi}) {
      std::string row(kMap[line]);
      if (line >= 1 && line <= kGridSize) {
        for (int col = 0; col < kGridSize; ++col) {
          TaxiState state{line - 1, col, passenger, kTo, 0};
          row[1 + 2 * col] = ActionSymbol(policies.greedy[EncodeState(state)]);
        }
      }
      out += row + "       ";
    }
    out += "\n";
  }
  return out;
}

}  // namespace taxirl
