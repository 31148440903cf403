// The terms both policy-gradient rules share (ActorCritic, worker/rules/actor_critic.h, and Vpg,
// worker/rules/vpg.h): the discount, the entropy bonus, the value loss's weight, the reward
// scale and the action mask, defined and checked once for both.
#pragma once

#include <string_view>

#include "common/base/status.h"
#include "common/net/actor_critic_net.h"
#include "common/training/train_options.h"

namespace taxirl {

// A default-constructed LossTerms holds TrainOptions{}'s values: TrainOptions is the one
// place a default is written.
struct LossTerms {
  double gamma = TrainOptions{}.gamma;                          // discount of the returns
  double entropy_beta = TrainOptions{}.entropy_beta;            // weight of the entropy bonus
  double value_coefficient = TrainOptions{}.value_coefficient;  // c_v of the value loss
  double reward_scale = TrainOptions{}.reward_scale;            // rewards' factor in the returns
  Masking masking = TrainOptions{}.masking;                     // invalid-action masking

  // OK when gamma is in (0, 1), entropy_beta >= 0, value_coefficient >= 0 and
  // reward_scale > 0; else "`rule`: required ..., got ...".
  [[nodiscard]] Status Validate(std::string_view rule) const;

  bool operator==(const LossTerms&) const = default;
};
LossTerms LossTermsFrom(const TrainOptions& options);

}  // namespace taxirl
