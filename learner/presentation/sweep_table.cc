#include "learner/presentation/sweep_table.h"

#include <algorithm>
#include <cstdio>

namespace taxirl {
namespace {

struct Spread {
  double median = 0.0, min = 0.0, max = 0.0;
};

Spread SpreadOf(std::vector<double> values) {
  if (values.empty()) return {};
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return {n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]), values.front(),
          values.back()};
}

std::string Format(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, format, value);
  return buffer;
}

}  // namespace

std::string SweepMarkdown(const std::vector<SweepRun>& runs, const std::string& title) {
  std::vector<double> seconds, steps;
  int solved = 0;
  std::string rows;
  for (const SweepRun& run : runs) {
    seconds.push_back(run.stats.seconds);
    steps.push_back(static_cast<double>(run.stats.env_steps));
    solved += run.stats.score.solved;
    rows += "| " + std::to_string(run.seed) + " | " + (run.stats.score.solved ? "yes" : "no") +
            " | " + Format("%.4f", run.stats.score.gap) + " | " +
            std::to_string(run.stats.env_steps) + " | " + Format("%.2f", run.stats.seconds) +
            " | " + run.stats.stop_reason + " | " + run.run_dir + " |\n";
  }
  const Spread s = SpreadOf(seconds), e = SpreadOf(steps);
  return "# " + title + "\n\n" +
         "| solved | seconds median (min-max) | env steps median (min-max) |\n" +
         "| --- | --- | --- |\n| " + std::to_string(solved) + "/" + std::to_string(runs.size()) +
         " | " + Format("%.2f", s.median) + " (" + Format("%.2f", s.min) + "-" +
         Format("%.2f", s.max) + ") | " + Format("%.0f", e.median) + " (" + Format("%.0f", e.min) +
         "-" + Format("%.0f", e.max) + ") |\n\n" +
         "| seed | solved | gap | env steps | seconds | stopped | run |\n" +
         "| --- | --- | --- | --- | --- | --- | --- |\n" + rows;
}

std::string SweepCsv(const std::vector<SweepRun>& runs) {
  std::string out = "seed,solved,gap,score,env_steps,seconds,stop_reason,run_dir\n";
  for (const SweepRun& run : runs) {
    out += std::to_string(run.seed) + "," + (run.stats.score.solved ? "true" : "false") + "," +
           Format("%.6g", run.stats.score.gap) + "," + Format("%.6g", run.stats.score.score) + "," +
           std::to_string(run.stats.env_steps) + "," + Format("%.3f", run.stats.seconds) + "," +
           run.stats.stop_reason + "," + run.run_dir + "\n";
  }
  return out;
}

}  // namespace taxirl
