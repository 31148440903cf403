// Optimisers on flat parameter vectors, and learning-rate schedules.
//
// An Optimizer is held by whoever applies updates (the parameter server: SPEC 5's shared
// RMSProp keeps its statistics g with the global model). Step() descends along a gradient
// of the loss:
//   - RMSProp (the A3C paper's form): g <- alpha g + (1 - alpha) d^2;
//                                      theta <- theta - lr d / sqrt(g + eps);
//   - Adam (Kingma & Ba, with bias correction);
//   - SGD: theta <- theta - lr d.
// Its state is a list of flat vectors and a step count, so a checkpoint can hold it.
// Not thread-safe.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string_view>
#include <vector>

#include "common/base/status.h"

namespace taxirl {

enum class OptimizerKind { kRmsProp, kAdam, kSgd };
std::string_view OptimizerName(OptimizerKind kind);  // "rmsprop", "adam", "sgd"

struct OptimizerOptions {
  OptimizerKind kind = OptimizerKind::kRmsProp;
  float rmsprop_alpha = 0.99f;    // decay of the squared-gradient average, [0, 1)
  float rmsprop_epsilon = 1e-5f;  // added to g under the square root, > 0
  float adam_beta1 = 0.9f;        // [0, 1)
  float adam_beta2 = 0.999f;      // [0, 1)
  float adam_epsilon = 1e-8f;     // added to sqrt(v), > 0

  Status Validate() const;
};

class Optimizer {
 public:
  // `options` must be valid. The state starts at zero.
  Optimizer(const OptimizerOptions& options, int64_t num_parameters);

  const OptimizerOptions& options() const { return options_; }
  int64_t num_parameters() const { return num_parameters_; }

  // One update of *parameters with `gradient` (both of size num_parameters()).
  void Step(float learning_rate, const Eigen::VectorXf& gradient, Eigen::VectorXf* parameters);

  // The state: RMSProp {g}; Adam {m, v}; SGD {}. And the number of steps taken.
  const std::vector<Eigen::VectorXf>& state() const { return state_; }
  int64_t steps() const { return steps_; }
  static int StateVectors(OptimizerKind kind);
  // Restores a state saved from state() and steps(); checks count and sizes.
  Status SetState(std::vector<Eigen::VectorXf> state, int64_t steps);

 private:
  OptimizerOptions options_;
  int64_t num_parameters_;
  std::vector<Eigen::VectorXf> state_;
  int64_t steps_ = 0;
};

enum class ScheduleKind { kConstant, kLinear };
std::string_view ScheduleName(ScheduleKind kind);  // "constant", "linear"

// The one default learning rate of the project: twice the 7e-4 usual for A3C on small
// tasks, it needs about 25% fewer env steps to solved, 5 seeds of 5 (bench/RESULTS.md,
// "Network and in-process training"). TrainOptions and the parameter server take it from here.
inline constexpr double kDefaultLearningRate = 1.4e-3;

// The learning rate as a function of the environment steps taken so far.
struct LearningRateSchedule {
  ScheduleKind kind = ScheduleKind::kConstant;
  double base = kDefaultLearningRate;  // the rate at step 0
  int64_t decay_steps = 0;             // kLinear: the rate falls linearly to 0 at this many steps

  double At(int64_t env_steps) const;
  Status Validate() const;
};

}  // namespace taxirl
