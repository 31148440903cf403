// The run's stats as a StatsReply (proto/taxirl.proto) travels: what the learner answers a
// StatsRequest with (`taxi status`, the launcher's progress line, the tests), and back.
// Every counter goes by its name in the reply's `counters` map (learner/training/
// run_counters.h); the gauges and scores have fields of their own. Reentrant functions.
#pragma once

#include "common/training/train_options.h"
#include "learner/training/training_stats.h"
#include "proto/taxirl.pb.h"

namespace taxirl {

// *reply gets `stats`, and the algorithm and game of `options`.
void StatsToWire(const TrainOptions& options, const TrainingStats& stats, wire::StatsReply* reply);

// The stats a reply carries: every counter of kRunCounters it names (the others stay 0),
// the gauges and the last score; a NaN sampled return is none.
TrainingStats StatsFromWire(const wire::StatsReply& reply);

}  // namespace taxirl
