// The learner's counters and gauges in the Prometheus text exposition format (version
// 0.0.4), what `/metrics` of the dashboard serves: every family with its HELP and TYPE
// lines, counters named *_total, seconds as the unit, one gauge per worker labelled by id.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "learner/service/learner_service.h"

namespace taxirl {

// `now` is the clock the workers' last_heard uses.
std::string PrometheusMetrics(const LearnerStats& stats, const std::vector<WorkerActivity>& workers,
                              std::chrono::steady_clock::time_point now);

}  // namespace taxirl
