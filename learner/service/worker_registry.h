// WorkerRegistry: the workers the learner has registered (SPEC 6), by id, and the policy
// that admits them:
//   - a live worker's id cannot be taken by another connection (no hijacking): it is free
//     once that worker has been silent for the liveness time and was forgotten; with CURVE
//     an id belongs to the client key that registered it (KeyMayUse);
//   - at most max_workers are registered at once;
//   - new ids come at most kRegistrationsPerSecond on average, kRegistrationBurst at once
//     (a TokenBucket): a real fleet registers once per worker (a launcher's 256 in a few
//     seconds), a flood of fake ids is refused cheaply. The same connection registering its
//     id again takes no token.
// It keeps each worker's liveness (when it was last heard from and last sent to), the
// heartbeats due and the silent workers to forget (Paranoid Pirate), and each worker's
// activity, published about once a second for other threads (activity()). What it admits
// and refuses is logged at a bounded rate (a flood writes a line a second, not one a frame).
//
// Time comes from the caller. Thread safety: one thread (the learner's serving thread)
// calls everything except activity(), which any thread may call.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/base/clock.h"
#include "common/base/log_limiter.h"
#include "common/wire/transport.h"
#include "learner/service/token_bucket.h"

namespace taxirl {

// One registered worker as the learner sees it (the dashboard's table). Counters start
// at its registration.
struct WorkerActivity {
  std::string id;
  uint64_t seed = 0;
  int64_t pushes = 0;    // gradients received
  int64_t rejected = 0;  // of them: stale, invalid, duplicate
  int64_t env_steps = 0;
  double steps_per_second = 0.0;  // over the last publication interval
  Clock::TimePoint last_heard;
};

class WorkerRegistry {
 public:
  static constexpr double kRegistrationsPerSecond = 50;
  static constexpr double kRegistrationBurst = 100;
  // How often activity() is brought up to date.
  static constexpr std::chrono::seconds kActivityPeriod{1};

  struct Worker {
    PeerId peer = {};
    std::string key = {};  // with CURVE, the client key that registered this id
    uint64_t seed = 0;
    Clock::TimePoint last_heard = {};
    Clock::TimePoint last_sent = {};
    int64_t pushes = 0;
    int64_t rejected = 0;
    int64_t env_steps = 0;
    int64_t env_steps_published = 0;  // env_steps at the last publication
  };

  enum class Admission { kNew, kAgain, kRefused };
  struct Registration {
    Admission admission = Admission::kRefused;
    std::string refusal = {};  // why, when refused: the worker is told to try again later
  };

  explicit WorkerRegistry(int max_workers);

  // Registers `id` at `peer` (with its client `key`, empty without CURVE), or refuses it
  // by the policy above. kAgain: the same connection registered it before; it starts
  // afresh.
  Registration Register(const std::string& id, const PeerId& peer, const std::string& key,
                        uint64_t seed, Clock::TimePoint now);

  // The worker `id` if it is registered at `peer`, heard from at `now`; else nullptr.
  Worker* Heard(const std::string& id, const PeerId& peer, Clock::TimePoint now);
  // The worker `id`, wherever it is; nullptr if none.
  Worker* Find(const std::string& id);
  // False when `id` is registered by another client key than `key`.
  bool KeyMayUse(const std::string& id, const std::string& key) const;

  // Calls send(id, peer) for every worker last sent to `interval` ago or more, and counts
  // it as sent to at `now`.
  void SendHeartbeats(Clock::TimePoint now, Clock::Duration interval,
                      const std::function<void(const std::string&, const PeerId&)>& send);
  // Forgets every worker silent for longer than `silence`; their ids.
  std::vector<std::string> ForgetSilent(Clock::TimePoint now, Clock::Duration silence);

  const std::map<std::string, Worker>& workers() const { return workers_; }
  int size() const { return static_cast<int>(workers_.size()); }

  // Brings activity() up to date, at most once per kActivityPeriod.
  void PublishActivity(Clock::TimePoint now);
  // The registered workers as last published (a copy; may lag by kActivityPeriod).
  std::vector<WorkerActivity> activity() const;

 private:
  Registration Refuse(std::string why, Clock::TimePoint now);

  int max_workers_;
  std::map<std::string, Worker> workers_;  // by id
  TokenBucket new_ids_;
  LogLimiter register_log_, forget_log_, refuse_log_;
  std::optional<Clock::TimePoint> published_;
  mutable std::mutex activity_mutex_;  // guards activity_
  std::vector<WorkerActivity> activity_;
};

}  // namespace taxirl
