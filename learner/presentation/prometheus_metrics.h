// The learner's counters and gauges in the Prometheus text exposition format (version
// 0.0.4), what `/metrics` of the dashboard serves: every family with its HELP and TYPE
// lines, the counters of kRunCounters (learner/training/run_counters.h) named as each
// entry says (*_total), seconds as the unit, one gauge per worker labelled by id.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "common/base/clock.h"
#include "learner/service/worker_registry.h"
#include "learner/training/training_stats.h"

namespace taxirl {

// `now` is on the clock the workers' last_heard is on.
std::string PrometheusMetrics(const TrainingStats& stats,
                              const std::vector<WorkerActivity>& workers, Clock::TimePoint now);

}  // namespace taxirl
