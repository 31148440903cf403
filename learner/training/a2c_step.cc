#include "learner/training/a2c_step.h"

#include <algorithm>

namespace taxirl {

void A2cStep::Add(const std::string& worker_id, const RolloutGradient& update, int64_t version,
                  Clock::time_point now) {
  if (gradients_.empty()) first_ = now;
  Entry& entry = gradients_[worker_id];
  entry.gradient = update.gradient;
  entry.version = version;
  entry.policy_loss = update.policy_loss;
  entry.value_loss = update.value_loss;
  entry.entropy = update.entropy;
  counters_.env_steps += update.env_steps;
  counters_.episodes_finished += update.episodes_finished;
  counters_.episode_return_sum += update.episode_return_sum;
}

void A2cStep::Forget(const std::string& worker_id) { gradients_.erase(worker_id); }

bool A2cStep::DeadlinePassed(Clock::time_point now) const {
  return !gradients_.empty() && now - first_ >= deadline_;
}

int64_t A2cStep::Take(RolloutGradient* mean, std::vector<std::string>* workers) {
  workers->clear();
  int64_t oldest = gradients_.begin()->second.version;
  mean->gradient.setZero(gradients_.begin()->second.gradient.size());
  mean->policy_loss = mean->value_loss = mean->entropy = 0.0;
  for (const auto& [id, entry] : gradients_) {
    mean->gradient += entry.gradient;
    mean->policy_loss += entry.policy_loss;
    mean->value_loss += entry.value_loss;
    mean->entropy += entry.entropy;
    oldest = std::min(oldest, entry.version);
    workers->push_back(id);
  }
  const double count = static_cast<double>(gradients_.size());
  mean->gradient /= static_cast<float>(count);
  mean->policy_loss /= count;
  mean->value_loss /= count;
  mean->entropy /= count;
  mean->env_steps = counters_.env_steps;
  mean->episodes_finished = counters_.episodes_finished;
  mean->episode_return_sum = counters_.episode_return_sum;
  gradients_.clear();
  counters_ = RolloutGradient();
  return oldest;
}

}  // namespace taxirl
