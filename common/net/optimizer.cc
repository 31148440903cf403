#include "common/net/optimizer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace taxirl {

namespace {

bool InUnitInterval(float x) { return x >= 0.0f && x < 1.0f; }

}  // namespace

std::string_view OptimizerName(OptimizerKind kind) {
  switch (kind) {
    case OptimizerKind::kRmsProp:
      return "rmsprop";
    case OptimizerKind::kAdam:
      return "adam";
    case OptimizerKind::kSgd:
      return "sgd";
  }
  return "?";
}

Status OptimizerOptions::Validate() const {
  if (!InUnitInterval(rmsprop_alpha)) {
    return Status::InvalidArgument("rmsprop-alpha: required [0, 1), got " +
                                   std::to_string(rmsprop_alpha));
  }
  if (!(rmsprop_epsilon > 0.0f)) {
    return Status::InvalidArgument("rmsprop-epsilon: required > 0, got " +
                                   std::to_string(rmsprop_epsilon));
  }
  if (!InUnitInterval(adam_beta1) || !InUnitInterval(adam_beta2)) {
    return Status::InvalidArgument("adam-beta1/adam-beta2: required [0, 1), got " +
                                   std::to_string(adam_beta1) + "/" + std::to_string(adam_beta2));
  }
  if (!(adam_epsilon > 0.0f)) {
    return Status::InvalidArgument("adam-epsilon: required > 0, got " +
                                   std::to_string(adam_epsilon));
  }
  return Status::Ok();
}

int Optimizer::StateVectors(OptimizerKind kind) {
  switch (kind) {
    case OptimizerKind::kRmsProp:
      return 1;
    case OptimizerKind::kAdam:
      return 2;
    case OptimizerKind::kSgd:
      return 0;
  }
  return 0;
}

Optimizer::Optimizer(const OptimizerOptions& options, int64_t num_parameters)
    : options_(options), num_parameters_(num_parameters) {
  if (!options.Validate().ok() || num_parameters < 0) {
    std::fprintf(stderr, "Optimizer: invalid options\n");
    std::abort();
  }
  state_.assign(StateVectors(options.kind), Eigen::VectorXf::Zero(num_parameters));
}

void Optimizer::Step(float learning_rate, const Eigen::VectorXf& gradient,
                     Eigen::VectorXf* parameters) {
  if (gradient.size() != num_parameters_ || parameters->size() != num_parameters_) {
    std::fprintf(stderr, "Optimizer::Step: required %lld parameters, got %lld and %lld\n",
                 static_cast<long long>(num_parameters_), static_cast<long long>(gradient.size()),
                 static_cast<long long>(parameters->size()));
    std::abort();
  }
  ++steps_;
  auto d = gradient.array();
  auto theta = parameters->array();
  switch (options_.kind) {
    case OptimizerKind::kRmsProp: {
      // g <- alpha g + (1 - alpha) d^2;  theta <- theta - lr d / sqrt(g + eps).
      auto g = state_[0].array();
      const float alpha = options_.rmsprop_alpha;
      g = alpha * g + (1.0f - alpha) * d.square();
      theta -= learning_rate * d * (g + options_.rmsprop_epsilon).rsqrt();
      break;
    }
    case OptimizerKind::kAdam: {
      auto m = state_[0].array();
      auto v = state_[1].array();
      const float beta1 = options_.adam_beta1;
      const float beta2 = options_.adam_beta2;
      m = beta1 * m + (1.0f - beta1) * d;
      v = beta2 * v + (1.0f - beta2) * d.square();
      const double t = static_cast<double>(steps_);
      const float m_correction = static_cast<float>(1.0 / (1.0 - std::pow(beta1, t)));
      const float v_correction = static_cast<float>(1.0 / (1.0 - std::pow(beta2, t)));
      theta -=
          learning_rate * (m * m_correction) / ((v * v_correction).sqrt() + options_.adam_epsilon);
      break;
    }
    case OptimizerKind::kSgd:
      theta -= learning_rate * d;
      break;
  }
}

Status Optimizer::SetState(std::vector<Eigen::VectorXf> state, int64_t steps) {
  const int wanted = StateVectors(options_.kind);
  if (static_cast<int>(state.size()) != wanted) {
    return Status::InvalidArgument(std::string(OptimizerName(options_.kind)) + " state: required " +
                                   std::to_string(wanted) + " vectors, got " +
                                   std::to_string(state.size()));
  }
  for (const Eigen::VectorXf& vector : state) {
    if (vector.size() != num_parameters_) {
      return Status::InvalidArgument("optimizer state: required vectors of " +
                                     std::to_string(num_parameters_) + " values, got " +
                                     std::to_string(vector.size()));
    }
    if (!vector.allFinite()) {
      return Status::InvalidArgument("optimizer state: required finite values, got NaN or inf");
    }
  }
  if (steps < 0) {
    return Status::InvalidArgument("optimizer state: required steps >= 0, got " +
                                   std::to_string(steps));
  }
  state_ = std::move(state);
  steps_ = steps;
  return Status::Ok();
}

std::string_view ScheduleName(ScheduleKind kind) {
  return kind == ScheduleKind::kConstant ? "constant" : "linear";
}

double LearningRateSchedule::At(int64_t env_steps) const {
  if (kind == ScheduleKind::kConstant || decay_steps <= 0) return base;
  const double remaining = 1.0 - static_cast<double>(env_steps) / static_cast<double>(decay_steps);
  return base * std::max(0.0, remaining);
}

Status LearningRateSchedule::Validate() const {
  if (!(base > 0.0) || !std::isfinite(base)) {
    return Status::InvalidArgument("learning-rate: required > 0, got " + std::to_string(base));
  }
  if (kind == ScheduleKind::kLinear && decay_steps <= 0) {
    return Status::InvalidArgument(
        "lr-decay-steps: required > 0 for the linear schedule (or a --max-steps), got " +
        std::to_string(decay_steps));
  }
  return Status::Ok();
}

}  // namespace taxirl
