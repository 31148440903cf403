#include "learner/service/push_admission.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>

namespace taxirl {
namespace {

std::string Number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

}  // namespace

PushLimits PushLimits::For(const TrainOptions& options, int max_rollouts_per_push) {
  int64_t steps_per_rollout = 0;
  switch (options.algorithm) {
    case Algorithm::kA3c:
      steps_per_rollout = options.t_max;
      break;
    case Algorithm::kA2c:
      steps_per_rollout = int64_t{options.a2c_envs} * options.a2c_steps;
      break;
    case Algorithm::kVpg:
      steps_per_rollout = int64_t{options.vpg_episodes} * options.game.time_limit;
      break;
    case Algorithm::kImpala:
    case Algorithm::kPpo:
      steps_per_rollout = int64_t{options.actor_envs} * options.unroll;
      break;
  }
  const RewardSettings& rewards = options.game.rewards;
  const double lowest = std::min({rewards.step, rewards.delivery, rewards.illegal});
  const double highest = std::max({rewards.step, rewards.delivery, rewards.illegal});
  PushLimits limits;
  limits.max_env_steps = steps_per_rollout * std::max(1, max_rollouts_per_push);
  limits.min_episode_return = std::min(0.0, lowest) * options.game.time_limit;
  limits.max_episode_return = std::max(0.0, highest) * options.game.time_limit;
  return limits;
}

double StableNorm(std::span<const float> values) {
  const Eigen::Map<const Eigen::VectorXf> map(values.data(),
                                              static_cast<Eigen::Index>(values.size()));
  // The float sum of squares is the fast path (vectorised; a double cast is not, and cost
  // ~60 us per push of the default model); it is exact to ~1e-6, plenty for a rule of 10x.
  // It overflows above ~1e19 and underflows below ~1e-19; then the sum is taken in double,
  // where a float's square cannot do either. NaN and inf propagate into both sums.
  const float fast = map.squaredNorm();
  if (std::isfinite(fast) && fast > 0.0f) return std::sqrt(static_cast<double>(fast));
  const double sum = map.cast<double>().squaredNorm();
  return std::isfinite(sum) ? std::sqrt(sum) : INFINITY;
}

PushAdmission::PushAdmission(const PushLimits& limits, const GradientRule& rule,
                             const NetworkShape& shape)
    : limits_(limits), rule_(rule), shape_(shape) {
  recent_norms_.reserve(static_cast<size_t>(std::max(1, rule_.window)));
  sorted_.reserve(recent_norms_.capacity());
}

Status PushAdmission::CheckCounters(int64_t env_steps, int64_t episodes,
                                    double sum_of_returns) const {
  if (env_steps < 1 || env_steps > limits_.max_env_steps) {
    return Status::InvalidArgument("env steps: required 1 to " +
                                   std::to_string(limits_.max_env_steps) +
                                   " (what the rollouts hold), got " + std::to_string(env_steps));
  }
  if (episodes < 0 || episodes > env_steps) {
    return Status::InvalidArgument("episodes: required 0 to the env steps (" +
                                   std::to_string(env_steps) + "), got " +
                                   std::to_string(episodes));
  }
  const double lowest = limits_.min_episode_return * static_cast<double>(episodes);
  const double highest = limits_.max_episode_return * static_cast<double>(episodes);
  if (!std::isfinite(sum_of_returns) || sum_of_returns < lowest || sum_of_returns > highest) {
    return Status::InvalidArgument("sum of returns: required finite and in [" + Number(lowest) +
                                   ", " + Number(highest) + "] for " + std::to_string(episodes) +
                                   " episodes, got " + Number(sum_of_returns));
  }
  return Status::Ok();
}

double PushAdmission::MedianNorm() const {
  if (recent_norms_.empty()) return 0.0;
  sorted_.assign(recent_norms_.begin(), recent_norms_.end());
  const size_t middle = sorted_.size() / 2;
  std::nth_element(sorted_.begin(), sorted_.begin() + static_cast<std::ptrdiff_t>(middle),
                   sorted_.end());
  return sorted_[middle];
}

Status PushAdmission::CheckGradient(std::span<const float> gradient, double* norm) {
  const double value = StableNorm(gradient);
  if (norm != nullptr) *norm = value;
  if (!std::isfinite(value)) {
    return Status::InvalidArgument("gradient: required finite values, got a value that is not");
  }
  if (accepted_ >= rule_.warmup) {
    const double median = MedianNorm();
    if (value > rule_.outlier_multiple * median) {
      ++outliers_;
      return Status::InvalidArgument("gradient norm " + Number(value) + ": required at most " +
                                     Number(rule_.outlier_multiple) + " x the median " +
                                     Number(median) + " of the last " +
                                     std::to_string(recent_norms_.size()) + " accepted");
    }
  }
  return Status::Ok();
}

Status PushAdmission::CheckPolicyHead(std::span<const float> gradient, double norm) {
  if (static_cast<int64_t>(gradient.size()) != shape_.num_parameters()) {
    return Status::InvalidArgument("gradient: required " + std::to_string(shape_.num_parameters()) +
                                   " values, got " + std::to_string(gradient.size()));
  }
  // The output layer is stored in x out, column-major (common/net/actor_critic_net.h): the
  // weight from hidden unit i into output k is at k * inputs + i; its biases follow.
  const int last = shape_.num_layers() - 1;
  const int64_t inputs = shape_.layer_inputs(last);
  const float* weights = gradient.data() + shape_.weight_offset(last);
  const float* biases = gradient.data() + shape_.bias_offset(last);
  // Row `row` (0..inputs-1: hidden unit `row`; inputs: the biases): the sum over the
  // actions and the sum of their sizes, in double, so that the check adds no rounding.
  auto sums = [&](int64_t row, double* sum, double* size) {
    *sum = 0.0;
    *size = 0.0;
    for (int k = 0; k < kNumActions; ++k) {
      const double value = row < inputs ? weights[k * inputs + row] : biases[k];
      *sum += value;
      *size += std::abs(value);
    }
  };
  const double floor = rule_.head_sum_floor * norm;
  for (int64_t row = 0; row <= inputs; ++row) {
    double sum, size;
    sums(row, &sum, &size);
    const double tolerance = rule_.head_sum_relative * size + floor;
    if (std::abs(sum) > tolerance) {
      ++implausible_;
      const std::string what =
          row < inputs ? "the policy head's weights from hidden unit " + std::to_string(row)
                       : std::string("the policy head's biases");
      return Status::InvalidArgument("gradient not of a softmax policy: " + what + " sum to " +
                                     Number(sum) + " over the actions, required 0 (within " +
                                     Number(tolerance) + ")");
    }
  }
  return Status::Ok();
}

void PushAdmission::Accepted(double norm) {
  ++accepted_;
  const size_t window = static_cast<size_t>(std::max(1, rule_.window));
  if (recent_norms_.size() < window) {
    recent_norms_.push_back(norm);
  } else {
    recent_norms_[next_] = norm;
  }
  next_ = (next_ + 1) % window;
}

}  // namespace taxirl
