// ExperienceActor: the acting half of IMPALA (SPEC 8), what a worker that only acts runs.
//
// It steps TrainOptions::actor_envs environments together for TrainOptions::unroll steps
// with the stochastic (masked) policy of the weights it holds, and records every step for
// the learner (common/training/experience.h): the state, the action, the game's reward, how
// the step ended, log mu(action | state) and the state it led to. Episodes go on across
// batches; an episode that ends inside a segment starts again at once. Environment e is
// seeded with Rng::DeriveSeed(seed, e), the actions come from a stream of their own, so a
// seed gives the same batches. It computes no gradient: the learner does
// (learner/experience/impala.h). Not thread-safe: one caller.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "common/base/random.h"
#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"
#include "common/training/experience.h"
#include "common/training/train_options.h"

namespace taxirl {

class ExperienceActor final : public ExperienceSource {
 public:
  // `options` must be valid.
  ExperienceActor(const TrainOptions& options, uint64_t seed);

  Eigen::VectorXf* weights_buffer() override { return &net_.mutable_parameters(); }
  void Collect(ExperienceBatch* out) override;
  std::vector<NamedRngState> SaveState() override;
  Status RestoreState(const std::vector<NamedRngState>& state) override;

 private:
  struct Env {
    TaxiWorld world;
    int state = 0;
    double episode_return = 0.0;  // game rewards so far in the current episode
  };

  int unroll_;
  Masking masking_;
  ActorCriticNet net_;  // one column per environment: the step's forward pass
  Rng rng_;
  std::vector<Env> envs_;
  std::vector<int> states_scratch_;
};

}  // namespace taxirl
