#include "learner/training/training_report.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "common/base/format.h"
#include "common/base/json_text.h"

#ifndef TAXIRL_VERSION
#define TAXIRL_VERSION "unknown"
#endif

namespace taxirl {
namespace {

// A measured value, or null when there is none (nlohmann writes NaN as null too).
nlohmann::ordered_json Maybe(const std::optional<double>& value) {
  return value ? nlohmann::ordered_json(*value) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json ScoreOrNull(double value, const TrainingStats& stats) {
  return stats.evaluations > 0 ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

int ReportedWorkers(const RunDescription& run, const TrainingStats& stats) {
  return run.launched_workers > 0 ? run.launched_workers : static_cast<int>(stats.workers_seen);
}

std::string Fixed(double value, int digits) {
  // Rewards near the double's range overflow the exact score: "inf" and "1e+308" rather
  // than "-nan" or a 309-digit number.
  if (std::isnan(value)) return "undefined";
  if (!(std::abs(value) < 1e15)) return RoundedNumber(value);
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

std::string OrDash(const std::optional<double>& value, int digits) {
  return value ? Fixed(*value, digits) : "-";
}

// The `key = value` lines of a config text as a JSON object (values as written).
nlohmann::ordered_json OptionsObject(const std::string& config_text) {
  nlohmann::ordered_json object = nlohmann::ordered_json::object();
  std::istringstream in(config_text);
  std::string line;
  while (std::getline(in, line)) {
    const size_t equals = line.find('=');
    if (line.empty() || line[0] == '#' || equals == std::string::npos) continue;
    auto trim = [](std::string text) {
      const size_t first = text.find_first_not_of(" \t\"");
      const size_t last = text.find_last_not_of(" \t\"");
      return first == std::string::npos ? std::string() : text.substr(first, last - first + 1);
    };
    object[trim(line.substr(0, equals))] = trim(line.substr(equals + 1));
  }
  return object;
}

}  // namespace

nlohmann::ordered_json ReportJson(const TrainOptions& options, const RunDescription& run,
                                  const TrainingStats& stats) {
  nlohmann::ordered_json report;
  report["algorithm"] = AlgorithmName(options.algorithm);
  report["game"] = GameName(options.game.game);
  report["gamma"] = options.gamma;
  report["seed"] = options.seed;
  AddCountsToJson(stats, &report);
  report["seconds"] = stats.seconds;
  report["score"] = ScoreOrNull(stats.score.score, stats);
  report["optimal_score"] = stats.score.optimal_score;
  report["gap"] = ScoreOrNull(stats.score.gap, stats);
  report["optimal_action_share"] = ScoreOrNull(stats.score.optimal_action_share, stats);
  report["solved"] = stats.evaluations > 0 && stats.score.solved;
  report["workers"] = ReportedWorkers(run, stats);
  report["steps_per_second"] = stats.steps_per_second;
  report["checkpoint"] = stats.checkpoint.empty() || !stats.checkpoint_error.empty()
                             ? nlohmann::ordered_json(nullptr)
                             : nlohmann::ordered_json(stats.checkpoint);
  report["version"] = stats.version;
  report["stochastic_score"] = Maybe(stats.stochastic_score);
  report["stop_reason"] = stats.stop_reason;
  report["run_dir"] = stats.run_dir.empty() ? nlohmann::ordered_json(nullptr)
                                            : nlohmann::ordered_json(stats.run_dir);
  report["mode"] = run.mode;
  return report;
}

void WriteReport(const TrainOptions& options, const RunDescription& run, const TrainingStats& stats,
                 ReportFormat format, std::ostream& out) {
  if (format == ReportFormat::kJson) {
    out << JsonText(ReportJson(options, run, stats)) << "\n";
    return;
  }
  const PolicyScore& score = stats.score;
  const bool scored = stats.evaluations > 0;
  std::string solved = "no check ran";
  if (scored) {
    solved = score.solved
                 ? "yes (gap " + Fixed(score.gap, 4) + " < " + ShortNumber(kSolvedGap) + ")"
                 : "no (gap " + Fixed(score.gap, 4) + ", solved needs < " +
                       ShortNumber(kSolvedGap) + ")";
  }
  out << run.program << ": " << AlgorithmName(options.algorithm) << " on "
      << options.game.Describe() << ", " << run.mode << ", " << ReportedWorkers(run, stats)
      << " worker(s)\n";
  if (!stats.run_dir.empty()) out << "  run:            " << stats.run_dir << "\n";
  out << "  stopped:        " << stats.stop_reason << "\n"
      << "  solved:         " << solved << "\n";
  if (scored) {
    out << "  score:          " << Fixed(score.score, 3) << " greedy (optimal "
        << Fixed(score.optimal_score, 3) << "), " << OrDash(stats.stochastic_score, 3)
        << " stochastic\n"
        << "  optimal action: " << Fixed(100.0 * score.optimal_action_share, 1)
        << "% of reachable states\n";
  }
  out << "  env steps:      " << stats.env_steps << " in " << Fixed(stats.seconds, 2) << " s ("
      << Fixed(stats.steps_per_second, 0) << " steps/s), " << stats.episodes << " episodes\n"
      << "  updates:        " << stats.updates << " (version " << stats.version << ")\n"
      << "  rejected:       " << RefusalPhrase(stats, Refusal::kPush) << "; "
      << RefusalPhrase(stats, Refusal::kFrame) << "\n"
      << "  refused:        " << RefusalPhrase(stats, Refusal::kConnection) << "\n"
      << "  gamma " << ShortNumber(options.gamma) << ", seed " << options.seed << "\n";
  if (!stats.checkpoint.empty()) {
    out << "  checkpoint:     " << stats.checkpoint
        << (stats.checkpoint_error.empty() ? "" : " (not written: " + stats.checkpoint_error + ")")
        << "\n";
  }
}

nlohmann::ordered_json MetricsStartLine(const TrainOptions& options, const RunDescription& run,
                                        const std::string& run_dir, const std::string& config_text,
                                        const std::string& time) {
  nlohmann::ordered_json line;
  line["event"] = "start";
  line["taxirl_version"] = TAXIRL_VERSION;
  line["algorithm"] = AlgorithmName(options.algorithm);
  line["game"] = GameName(options.game.game);
  line["seed"] = options.seed;
  line["mode"] = run.mode;
  line["program"] = run.program;
  line["run_dir"] =
      run_dir.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(run_dir);
  line["time"] = time;
  line["options"] = OptionsObject(config_text);
  return line;
}

nlohmann::ordered_json MetricsResumeLine(const TrainingStats& resumed, const std::string& time) {
  nlohmann::ordered_json line;
  line["event"] = "resume";
  line["time"] = time;
  line["seconds"] = resumed.seconds;
  line["env_steps"] = resumed.env_steps;
  line["updates"] = resumed.updates;
  return line;
}

nlohmann::ordered_json MetricsCheckLine(const TrainingStats& stats) {
  nlohmann::ordered_json line;
  line["event"] = "check";
  line["seconds"] = stats.seconds;
  line["version"] = stats.version;
  AddCountsToJson(stats, &line);
  line["workers"] = stats.workers_alive;
  line["steps_per_second"] = stats.steps_per_second;
  line["sampled_return"] = Maybe(stats.sampled_return);
  line["score"] = stats.score.score;
  line["gap"] = stats.score.gap;
  line["optimal_action_share"] = stats.score.optimal_action_share;
  line["solved"] = stats.score.solved;
  line["stochastic_score"] = Maybe(stats.stochastic_score);
  line["policy_loss"] = Maybe(stats.policy_loss);
  line["value_loss"] = Maybe(stats.value_loss);
  line["entropy"] = Maybe(stats.entropy);
  line["learning_rate"] = stats.learning_rate;
  line["gradient_norm"] = Maybe(stats.gradient_norm);
  line["worker_steps_per_second"] = stats.worker_steps_per_second;
  return line;
}

std::string CostLine(const ServiceCost& cost) {
  std::string line = "cost: " + std::to_string(cost.pushes) + " pushes in " +
                     Fixed(cost.seconds, 3) + " s, " + Fixed(cost.cpu_seconds, 3) +
                     " s CPU (all threads)";
  if (cost.pushes > 0) {
    line += ", " + Fixed(1e6 * cost.cpu_seconds / static_cast<double>(cost.pushes), 2) +
            " us CPU per push";
  }
  line += "; exact checks " + Fixed(cost.evaluation_seconds, 4) + " s";
  if (cost.seconds > 0.0) {
    line += " (" + Fixed(100.0 * cost.evaluation_seconds / cost.seconds, 1) + "% of the run)";
  }
  return line + "; " + std::to_string(cost.a2c_left_out) + " workers left out of a2c steps";
}

std::string ProgressLine(const TrainingStats& stats) {
  std::string line =
      "version " + std::to_string(stats.version) + " | " + std::to_string(stats.env_steps) +
      " steps | " + Fixed(stats.steps_per_second, 0) + " steps/s | " +
      std::to_string(stats.workers_alive) + " workers | return " + OrDash(stats.sampled_return, 1) +
      " | score " + Fixed(stats.score.score, 2) + " | gap " + Fixed(stats.score.gap, 3);
  if (!stats.run_dir.empty()) line += " | " + stats.run_dir;
  return line;
}

}  // namespace taxirl
