#include "learner/service/worker_registry.h"

#include <spdlog/spdlog.h>

namespace taxirl {
namespace {

std::string NotLogged(int64_t suppressed, const char* what) {
  return suppressed > 0 ? fmt::format(" ({} {} not logged)", suppressed, what) : "";
}

}  // namespace

WorkerRegistry::WorkerRegistry(int max_workers)
    : max_workers_(max_workers), new_ids_(kRegistrationsPerSecond, kRegistrationBurst) {}

WorkerRegistry::Registration WorkerRegistry::Register(const std::string& id, const PeerId& peer,
                                                      const std::string& key, uint64_t seed,
                                                      Clock::TimePoint now) {
  auto existing = workers_.find(id);
  const bool known = existing != workers_.end();
  if (known && existing->second.peer != peer) {
    // Without CURVE a worker id is all a peer shows; the one alive keeps it until it is
    // forgotten, so that a peer re-registering another's id cannot make it lose pushes.
    return Refuse("worker id '" + id +
                      "' is in use by a live connection; it is free once that worker has been "
                      "silent for the liveness time",
                  now);
  }
  if (!known && size() >= max_workers_) {
    return Refuse("the learner has the most workers it takes (--max-workers " +
                      std::to_string(max_workers_) + ")",
                  now);
  }
  if (!known && !new_ids_.TryTake(now)) {
    return Refuse("too many registrations at once (at most " +
                      std::to_string(static_cast<int>(kRegistrationsPerSecond)) +
                      " new workers a second); try again later",
                  now);
  }
  workers_[id] =
      Worker{.peer = peer, .key = key, .seed = seed, .last_heard = now, .last_sent = now};
  if (int64_t suppressed = 0; register_log_.Allow(now, &suppressed)) {
    spdlog::info(fmt::runtime("learner: worker '{}' {} (seed {}), {} alive{}"), id,
                 known ? "registered again" : "registered", seed, workers_.size(),
                 NotLogged(suppressed, "registrations"));
  }
  return {.admission = known ? Admission::kAgain : Admission::kNew};
}

WorkerRegistry::Registration WorkerRegistry::Refuse(std::string why, Clock::TimePoint now) {
  if (int64_t suppressed = 0; refuse_log_.Allow(now, &suppressed)) {
    spdlog::warn(fmt::runtime("learner: registration refused: {}{}"), why,
                 NotLogged(suppressed, "more refusals"));
  }
  return {.admission = Admission::kRefused, .refusal = std::move(why)};
}

WorkerRegistry::Worker* WorkerRegistry::Heard(const std::string& id, const PeerId& peer,
                                              Clock::TimePoint now) {
  auto it = workers_.find(id);
  if (it == workers_.end() || it->second.peer != peer) return nullptr;
  it->second.last_heard = now;
  return &it->second;
}

WorkerRegistry::Worker* WorkerRegistry::Find(const std::string& id) {
  auto it = workers_.find(id);
  return it == workers_.end() ? nullptr : &it->second;
}

bool WorkerRegistry::KeyMayUse(const std::string& id, const std::string& key) const {
  auto it = workers_.find(id);
  return it == workers_.end() || it->second.key == key;
}

void WorkerRegistry::SendHeartbeats(
    Clock::TimePoint now, Clock::Duration interval,
    const std::function<void(const std::string&, const PeerId&)>& send) {
  for (auto& [id, worker] : workers_) {
    if (now - worker.last_sent < interval) continue;
    send(id, worker.peer);
    worker.last_sent = now;
  }
}

std::vector<std::string> WorkerRegistry::ForgetSilent(Clock::TimePoint now,
                                                      Clock::Duration silence) {
  std::vector<std::string> forgotten;
  for (auto it = workers_.begin(); it != workers_.end();) {
    if (now - it->second.last_heard <= silence) {
      ++it;
      continue;
    }
    if (int64_t suppressed = 0; forget_log_.Allow(now, &suppressed)) {
      spdlog::info(
          fmt::runtime("learner: worker '{}' silent for {} ms, forgotten{}"), it->first,
          std::chrono::duration_cast<std::chrono::milliseconds>(now - it->second.last_heard)
              .count(),
          NotLogged(suppressed, "more"));
    }
    forgotten.push_back(it->first);
    it = workers_.erase(it);
  }
  return forgotten;
}

void WorkerRegistry::PublishActivity(Clock::TimePoint now) {
  if (published_ && now - *published_ < kActivityPeriod) return;
  const double seconds =
      published_ ? std::chrono::duration<double>(now - *published_).count() : 0.0;
  published_ = now;
  std::vector<WorkerActivity> table;
  table.reserve(workers_.size());
  for (auto& [id, worker] : workers_) {
    const int64_t steps = worker.env_steps - worker.env_steps_published;
    worker.env_steps_published = worker.env_steps;
    table.push_back(
        WorkerActivity{.id = id,
                       .seed = worker.seed,
                       .pushes = worker.pushes,
                       .rejected = worker.rejected,
                       .env_steps = worker.env_steps,
                       .steps_per_second = seconds > 0 ? static_cast<double>(steps) / seconds : 0.0,
                       .last_heard = worker.last_heard});
  }
  std::lock_guard<std::mutex> lock(activity_mutex_);
  activity_ = std::move(table);
}

std::vector<WorkerActivity> WorkerRegistry::activity() const {
  std::lock_guard<std::mutex> lock(activity_mutex_);
  return activity_;
}

}  // namespace taxirl
