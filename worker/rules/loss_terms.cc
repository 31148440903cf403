#include "worker/rules/loss_terms.h"

#include <string>

namespace taxirl {

Status LossTerms::Validate(std::string_view rule) const {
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

LossTerms LossTermsFrom(const TrainOptions& options) {
  LossTerms terms;
  terms.gamma = options.gamma;
  terms.entropy_beta = options.entropy_beta;
  terms.value_coefficient = options.value_coefficient;
  terms.reward_scale = options.reward_scale;
  terms.masking = options.masking;
  return terms;
}

}  // namespace taxirl
