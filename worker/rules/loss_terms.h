// The terms both policy-gradient rules share (ActorCritic, worker/rules/actor_critic.h, and Vpg,
// worker/rules/vpg.h): the discount, the entropy bonus, the value loss's weight and the reward
// scale, checked once for both.
#pragma once

#include <string_view>

#include "common/base/status.h"

namespace taxirl {

// OK when gamma is in (0, 1), entropy_beta >= 0, value_coefficient >= 0 and
// reward_scale > 0; else "`rule`: required ..., got ...".
[[nodiscard]] Status CheckLossTerms(std::string_view rule, double gamma, double entropy_beta,
                                    double value_coefficient, double reward_scale);

}  // namespace taxirl
