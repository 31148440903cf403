// The results table of a seed sweep (`taxi sweep`): one row per run, and the summary the
// sweep is for: the share of runs solved and the median, min and max seconds and env
// steps, over all runs (a run that did not solve counts with its stopping point). As
// markdown for people and CSV for scripts. Reentrant functions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "learner/training/training_stats.h"

namespace taxirl {

struct SweepRun {
  uint64_t seed = 0;
  std::string run_dir;
  TrainingStats stats;
};

std::string SweepMarkdown(const std::vector<SweepRun>& runs, const std::string& title);
std::string SweepCsv(const std::vector<SweepRun>& runs);

}  // namespace taxirl
