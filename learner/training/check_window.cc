#include "learner/training/check_window.h"

#include <cmath>

namespace taxirl {
namespace {

std::optional<double> MeanOrNothing(double sum, int64_t count) {
  if (count == 0) return std::nullopt;
  return sum / static_cast<double>(count);
}

}  // namespace

void CheckWindow::StartAt(const TrainingCounters& counters, double seconds) {
  updates_at_close_ = counters.updates;
  episodes_at_close_ = counters.episodes;
  returns_at_close_ = counters.episode_return_sum;
  seconds_at_close_ = seconds;
}

void CheckWindow::Applied(const RolloutGradient& update, double gradient_norm,
                          const std::string& worker) {
  if (!worker.empty()) worker_steps_[worker] += update.env_steps;
  gradient_norm_sum_ += gradient_norm;
  ++gradient_norms_;
  if (std::isfinite(update.policy_loss) && std::isfinite(update.entropy)) {
    policy_loss_sum_ += update.policy_loss;
    entropy_sum_ += update.entropy;
    ++policy_losses_;
  }
  if (std::isfinite(update.value_loss)) {
    value_loss_sum_ += update.value_loss;
    ++value_losses_;
  }
}

CheckWindow::Means CheckWindow::Close(const TrainingCounters& counters, double seconds) {
  Means means;
  const int64_t episodes = counters.episodes - episodes_at_close_;
  const double returns = counters.episode_return_sum - returns_at_close_;
  means.sampled_return = MeanOrNothing(returns, episodes);
  means.policy_loss = MeanOrNothing(policy_loss_sum_, policy_losses_);
  means.entropy = MeanOrNothing(entropy_sum_, policy_losses_);
  means.value_loss = MeanOrNothing(value_loss_sum_, value_losses_);
  means.gradient_norm = MeanOrNothing(gradient_norm_sum_, gradient_norms_);
  const double interval = seconds - seconds_at_close_;
  for (auto& [worker, steps] : worker_steps_) {
    means.worker_steps_per_second[worker] =
        interval > 0 ? static_cast<double>(steps) / interval : 0.0;
    steps = 0;
  }
  updates_at_close_ = counters.updates;
  episodes_at_close_ = counters.episodes;
  returns_at_close_ = counters.episode_return_sum;
  seconds_at_close_ = seconds;
  policy_loss_sum_ = value_loss_sum_ = entropy_sum_ = gradient_norm_sum_ = 0.0;
  policy_losses_ = value_losses_ = gradient_norms_ = 0;
  return means;
}

}  // namespace taxirl
