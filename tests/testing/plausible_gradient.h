// Made-up gradients that a learner takes: PushAdmission::CheckPolicyHead
// (learner/service/push_admission.h) refuses any gradient whose policy head's rows do not sum to
// zero over the actions, as a real one's do. Tests that push patterns of their own (to see
// order, means, clipping in the weights) pass them through this first.
#pragma once

#include <Eigen/Core>

#include "common/net/actor_critic_net.h"

namespace taxirl::testutil {

// Subtracts from each row of the policy head (the weights from one hidden unit into the
// kNumActions logits, and the logits' biases) its mean over the actions; the rest of
// `gradient` (the hidden layers, the value head) stays as it is.
inline Eigen::VectorXf WithZeroSumPolicyHead(const NetworkShape& shape, Eigen::VectorXf gradient) {
  const int last = shape.num_layers() - 1;
  const int64_t inputs = shape.layer_inputs(last);
  float* weights = gradient.data() + shape.weight_offset(last);  // in x out, column-major
  float* biases = gradient.data() + shape.bias_offset(last);
  for (int64_t row = 0; row <= inputs; ++row) {
    auto at = [&](int k) -> float& { return row < inputs ? weights[k * inputs + row] : biases[k]; };
    double sum = 0.0;
    for (int k = 0; k < kNumActions; ++k) sum += at(k);
    const float mean = static_cast<float>(sum / kNumActions);
    for (int k = 0; k < kNumActions; ++k) at(k) -= mean;
  }
  return gradient;
}

}  // namespace taxirl::testutil
