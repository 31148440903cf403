#include "learner/service/a2c_round.h"

namespace taxirl {

void A2cRound::Add(const RolloutGradient& update, int64_t version, PushAnswer answer,
                   Clock::TimePoint now) {
  step_.Add(answer.worker_id, update, version, now);
  excused_.erase(answer.worker_id);
  std::string id = answer.worker_id;
  answers_[std::move(id)] = std::move(answer);
}

void A2cRound::Forget(const std::string& worker_id) {
  step_.Forget(worker_id);
  answers_.erase(worker_id);
  excused_.erase(worker_id);
}

std::optional<A2cRound::Step> A2cRound::TakeIfDue(const WorkerRegistry& live, Clock::TimePoint now,
                                                  RolloutGradient* mean,
                                                  std::vector<PushAnswer>* answers) {
  if (step_.empty()) return std::nullopt;
  int missing = 0;
  for (const auto& [id, worker] : live.workers()) {
    missing += (step_.Has(id) || excused_.count(id) > 0) ? 0 : 1;
  }
  // The step waits for every live worker that has not been excused, up to its deadline.
  if (missing > 0 && !step_.DeadlinePassed(now)) return std::nullopt;
  for (const auto& [id, worker] : live.workers()) {
    if (!step_.Has(id)) excused_.insert(id);
  }
  Step step{.oldest_version = step_.Take(mean, &contributors_), .left_out = missing};
  for (const std::string& id : contributors_) {
    auto it = answers_.find(id);
    if (it == answers_.end()) continue;
    answers->push_back(std::move(it->second));
    answers_.erase(it);
  }
  return step;
}

}  // namespace taxirl
