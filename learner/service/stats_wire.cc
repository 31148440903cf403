#include "learner/service/stats_wire.h"

#include <cmath>
#include <string>

namespace taxirl {

void StatsToWire(const TrainOptions& options, const TrainingStats& stats, wire::StatsReply* reply) {
  reply->set_version(static_cast<uint64_t>(stats.version));
  reply->set_workers_alive(stats.workers_alive);
  reply->set_seconds(stats.seconds);
  reply->set_steps_per_second(stats.steps_per_second);
  reply->set_sampled_return(stats.sampled_return.value_or(NAN));
  reply->set_score(stats.score.score);
  reply->set_optimal_score(stats.score.optimal_score);
  reply->set_gap(stats.score.gap);
  reply->set_solved(stats.score.solved);
  reply->set_finished(stats.finished);
  reply->set_algorithm(std::string(AlgorithmName(options.algorithm)));
  reply->set_game(std::string(GameName(options.game.game)));
  auto& counters = *reply->mutable_counters();
  for (const RunCounter& counter : kRunCounters) {
    counters[std::string(counter.name)] = stats.*counter.member;
  }
}

TrainingStats StatsFromWire(const wire::StatsReply& reply) {
  TrainingStats stats;
  stats.version = static_cast<int64_t>(reply.version());
  stats.workers_alive = reply.workers_alive();
  stats.seconds = reply.seconds();
  stats.steps_per_second = reply.steps_per_second();
  if (std::isfinite(reply.sampled_return())) stats.sampled_return = reply.sampled_return();
  stats.score.score = reply.score();
  stats.score.optimal_score = reply.optimal_score();
  stats.score.gap = reply.gap();
  stats.score.solved = reply.solved();
  stats.finished = reply.finished();
  for (const RunCounter& counter : kRunCounters) {
    const auto found = reply.counters().find(std::string(counter.name));
    if (found != reply.counters().end()) stats.*counter.member = found->second;
  }
  return stats;
}

}  // namespace taxirl
