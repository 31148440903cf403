#include "worker/rules/loss_terms.h"

#include <string>

namespace taxirl {

Status CheckLossTerms(std::string_view rule, double gamma, double entropy_beta,
                      double value_coefficient, double reward_scale) {
  const std::string prefix(rule);
  if (!(gamma > 0.0 && gamma < 1.0)) {
    return Status::InvalidArgument(prefix + ": required gamma in (0, 1), got " +
                                   std::to_string(gamma));
  }
  if (!(entropy_beta >= 0.0) || !(value_coefficient >= 0.0) || !(reward_scale > 0.0)) {
    return Status::InvalidArgument(
        prefix + ": required entropy_beta >= 0, value_coefficient >= 0, reward_scale > 0");
  }
  return Status::Ok();
}

}  // namespace taxirl
