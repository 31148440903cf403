#include "deploy/cli/watched_agent.h"

#include <memory>

#include "common/files/checkpoint.h"
#include "common/files/checkpoint_network.h"
#include "common/net/actor_critic_net.h"
#include "common/training/train_options.h"
#include "learner/tabular/policy_csv.h"

namespace taxirl::commands {

Result<Watched> FromCheckpoint(const std::string& path) {
  Result<Checkpoint> checkpoint = LoadCheckpoint(path);
  if (!checkpoint.ok()) return checkpoint.status();
  const std::shared_ptr<ActorCriticNet> net = NetworkFromCheckpoint(*checkpoint);
  // The critic learns returns times the reward scale of the run.
  double reward_scale = TrainOptions{}.reward_scale;
  if (auto it = checkpoint->options.find("reward-scale"); it != checkpoint->options.end()) {
    const double given = std::strtod(it->second.c_str(), nullptr);
    if (given > 0) reward_scale = given;
  }
  const Masking masking = checkpoint->masking;
  Watched watched;
  watched.game = checkpoint->game;
  watched.description = "checkpoint " + path + ": " +
                        std::string(AlgorithmName(checkpoint->algorithm)) + ", " +
                        checkpoint->shape.Describe();
  watched.agent = [net, masking, reward_scale](int state) {
    net->ForwardAt(0, state);
    const ActionMask mask = PolicyMask(state, masking);
    StateView view;
    MaskedSoftmax(net->output(0), mask, view.probabilities.data());
    view.greedy = GreedyAction(net->output(0), mask);
    view.value = net->value(0) / reward_scale;
    return view;
  };
  return watched;
}

Result<Watched> FromPolicyCsv(const std::string& path) {
  Result<GamePolicyTable> read = ReadGamePolicyTable(path);
  if (!read.ok()) return read.status();
  Watched watched;
  watched.game.game = read->game;
  auto policy = std::make_shared<PolicyTable>(std::move(read->table));
  watched.description = "tabular policy " + path;
  watched.agent = [policy](int state) {
    StateView view;
    view.greedy = policy->actions[state];
    view.probabilities[view.greedy] = 1.0f;
    if (!policy->values.empty()) view.value = policy->values[state];
    return view;
  };
  return watched;
}

}  // namespace taxirl::commands
