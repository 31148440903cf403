// PPO's learner: the gradient of a minibatch step is the derivative of the clipped-surrogate
// loss, computed here naively (a softmax in double, GAE by its recursion, min and clip
// written out) and differentiated by central differences; the passes over a batch are
// seeded.

#include "learner/experience/ppo.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "worker/rules/experience_actor.h"

namespace taxirl {
namespace {

TrainOptions Small(Game game) {
  TrainOptions options;
  options.algorithm = Algorithm::kPpo;
  options.game.game = game;
  options.game.time_limit = 30;  // truncations inside the batch
  options.hidden = {16};
  options.actor_envs = 4;
  options.unroll = 12;
  options.entropy_beta = 0.05;  // a term large enough to be seen
  return options;
}

Eigen::VectorXf InitialWeights(const NetworkShape& shape, uint64_t seed) {
  ActorCriticNet net(shape, 1);
  net.Initialize(seed);
  return net.parameters();
}

// The per-step numbers of the loss at some weights.
struct StepOutputs {
  std::vector<double> log_probability, entropy, value;
};

StepOutputs Outputs(const TrainOptions& o, const ExperienceBatch& batch,
                    const Eigen::VectorXf& weights) {
  ActorCriticNet net(o.network_shape(), 1);
  net.mutable_parameters() = weights;
  StepOutputs out;
  for (size_t i = 0; i < batch.states.size(); ++i) {
    net.ForwardAt(0, batch.states[i]);
    const ActionMask mask = PolicyMask(batch.states[i], o.masking);
    double top = -INFINITY;
    for (int a = 0; a < kNumActions; ++a) {
      if (mask.allows(a)) top = std::max(top, static_cast<double>(net.output(0)[a]));
    }
    double total = 0.0;
    for (int a = 0; a < kNumActions; ++a) {
      if (mask.allows(a)) total += std::exp(net.output(0)[a] - top);
    }
    double entropy = 0.0;
    for (int a = 0; a < kNumActions; ++a) {
      if (!mask.allows(a)) continue;
      const double log_p = net.output(0)[a] - top - std::log(total);
      entropy -= std::exp(log_p) * log_p;
    }
    out.log_probability.push_back(net.output(0)[batch.actions[i]] - top - std::log(total));
    out.entropy.push_back(entropy);
    out.value.push_back(net.value(0));
  }
  return out;
}

double Value(const TrainOptions& o, const Eigen::VectorXf& weights, int state) {
  ActorCriticNet net(o.network_shape(), 1);
  net.mutable_parameters() = weights;
  net.ForwardAt(0, state);
  return net.value(0);
}

// GAE by its recursion over each segment, with the values of `weights`; the advantages
// normalised over the whole batch (one minibatch) as the options say, and the value targets.
void NaiveAdvantages(const TrainOptions& o, const ExperienceBatch& batch,
                     const Eigen::VectorXf& weights, std::vector<double>* normalised,
                     std::vector<double>* targets) {
  const int n = static_cast<int>(batch.states.size());
  std::vector<double> advantages(n);
  targets->assign(n, 0.0);
  for (int e = 0; e < batch.num_envs; ++e) {
    double next_advantage = 0.0;
    for (int t = batch.steps - 1; t >= 0; --t) {
      const int i = e * batch.steps + t;
      const double v = Value(o, weights, batch.states[i]);
      const double next = batch.ends[i] == SegmentStepEnd::kTerminal
                              ? 0.0
                              : Value(o, weights, batch.next_states[i]);
      const double delta = batch.rewards[i] * o.reward_scale + o.gamma * next - v;
      const bool traced = batch.ends[i] == SegmentStepEnd::kContinues && t + 1 < batch.steps;
      advantages[i] = delta + (traced ? o.gamma * o.gae_lambda * next_advantage : 0.0);
      (*targets)[i] = advantages[i] + v;
      next_advantage = advantages[i];
    }
  }
  if (o.ppo_normalize == TrainOptions::AdvantageNormalization::kNone) {
    *normalised = advantages;
    return;
  }
  double mean = 0.0;
  for (double a : advantages) mean += a / n;
  double squares = 0.0;
  for (double a : advantages) squares += (a - mean) * (a - mean);
  const double deviation = std::sqrt(squares / (n - 1));
  normalised->clear();
  for (double a : advantages) normalised->push_back((a - mean) / (deviation + 1e-8));
}

double NaiveLoss(const TrainOptions& o, const ExperienceBatch& batch,
                 const Eigen::VectorXf& weights, const std::vector<double>& advantages,
                 const std::vector<double>& targets) {
  const StepOutputs out = Outputs(o, batch, weights);
  double loss = 0.0;
  for (size_t i = 0; i < advantages.size(); ++i) {
    const double ratio = std::exp(out.log_probability[i] - batch.behaviour_log_probs[i]);
    const double clipped = std::clamp(ratio, 1.0 - o.ppo_clip, 1.0 + o.ppo_clip);
    const double surrogate = std::min(ratio * advantages[i], clipped * advantages[i]);
    loss += -surrogate - o.entropy_beta * out.entropy[i] +
            o.value_coefficient * 0.5 * std::pow(out.value[i] - targets[i], 2);
  }
  return loss / static_cast<double>(advantages.size());
}

TEST(PpoLearnerTest, AStepsGradientIsTheClippedLossGradientByCentralDifferences) {
  for (const auto& [game, normalize] :
       {std::pair{Game::kClassic, TrainOptions::AdvantageNormalization::kPerMinibatch},
        std::pair{Game::kThreePassengers, TrainOptions::AdvantageNormalization::kPerMinibatch},
        std::pair{Game::kClassic, TrainOptions::AdvantageNormalization::kNone}}) {
    SCOPED_TRACE(std::string(GameName(game)) +
                 (normalize == TrainOptions::AdvantageNormalization::kNone ? ", raw" : ""));
    TrainOptions options = Small(game);
    options.ppo_normalize = normalize;
    options.ppo_epochs = 1;
    options.ppo_minibatches = 1;  // one step over the whole batch: a loss to differentiate
    const Eigen::VectorXf behaviour = InitialWeights(options.network_shape(), 2);
    ExperienceActor actor(options, 9);
    *actor.weights_buffer() = behaviour;
    ExperienceBatch batch;
    actor.Collect(&batch);
    // The learner's weights differ from the actor's, so that ratios leave the clip range.
    Eigen::VectorXf weights = behaviour + 2.0f * InitialWeights(options.network_shape(), 3);
    std::vector<double> advantages, targets;
    NaiveAdvantages(options, batch, weights, &advantages, &targets);
    const StepOutputs at = Outputs(options, batch, weights);
    int clipped = 0, unclipped = 0;
    for (size_t i = 0; i < advantages.size(); ++i) {
      const double ratio = std::exp(at.log_probability[i] - batch.behaviour_log_probs[i]);
      const bool active = (advantages[i] > 0 && ratio > 1 + options.ppo_clip) ||
                          (advantages[i] < 0 && ratio < 1 - options.ppo_clip);
      (active ? clipped : unclipped) += 1;
    }
    ASSERT_GT(clipped, 0) << "some steps' surrogate is clipped";
    ASSERT_GT(unclipped, 0);

    PpoLearner learner(options);
    learner.Prepare(std::span<const float>(weights.data(), weights.size()), batch, 11);
    Eigen::VectorXf gradient;
    learner.NextStepGradient(weights, &gradient);
    ASSERT_EQ(gradient.size(), weights.size());
    ASSERT_GT(gradient.norm(), 1e-3f);
    const float h = 1e-2f;
    for (int64_t p = 0; p < weights.size(); ++p) {
      Eigen::VectorXf up = weights, down = weights;
      up[p] += h;
      down[p] -= h;
      const double numeric = (NaiveLoss(options, batch, up, advantages, targets) -
                              NaiveLoss(options, batch, down, advantages, targets)) /
                             (2.0 * h);
      ASSERT_NEAR(gradient[p], numeric, 2e-3 + 0.02 * std::abs(numeric)) << "parameter " << p;
    }
    const RolloutGradient summary = learner.Summary();
    EXPECT_EQ(summary.env_steps, batch.env_steps());
    EXPECT_EQ(summary.episodes_finished, batch.episodes_finished);
    EXPECT_NEAR(summary.policy_loss - options.entropy_beta * summary.entropy +
                    options.value_coefficient * summary.value_loss,
                NaiveLoss(options, batch, weights, advantages, targets), 1e-4);
  }
}

// Every pass shuffles the batch into minibatches in an order drawn from the seed: the same
// seed makes the same steps, another seed other minibatches.
TEST(PpoLearnerTest, ThePassesOverABatchFollowTheShuffleSeed) {
  const TrainOptions options = Small(Game::kClassic);  // 4 epochs of 4 minibatches
  const Eigen::VectorXf weights = InitialWeights(options.network_shape(), 2);
  ExperienceActor actor(options, 9);
  *actor.weights_buffer() = weights;
  ExperienceBatch batch;
  actor.Collect(&batch);
  const std::span<const float> view(weights.data(), weights.size());
  const auto gradients = [&](uint64_t seed) {
    PpoLearner learner(options);
    learner.Prepare(view, batch, seed);
    std::vector<Eigen::VectorXf> all(learner.num_steps());
    for (Eigen::VectorXf& g : all) learner.NextStepGradient(weights, &g);
    return all;
  };
  const std::vector<Eigen::VectorXf> first = gradients(11), again = gradients(11),
                                     other = gradients(12);
  ASSERT_EQ(first.size(), 16u);
  for (size_t k = 0; k < first.size(); ++k) EXPECT_TRUE(first[k] == again[k]) << "step " << k;
  EXPECT_FALSE(first[0] == other[0]) << "another seed, other minibatches";
  for (const Eigen::VectorXf& g : first) {
    EXPECT_TRUE(g.allFinite());
    EXPECT_GT(g.norm(), 0.0f);
  }
  EXPECT_FALSE(first[0] == first[4]) << "a new pass, a new order";
}

}  // namespace
}  // namespace taxirl
