#include "learner/tabular/solve_report.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "common/base/format.h"
#include "common/base/json_text.h"

namespace taxirl {
namespace {

std::string Printf(const char* format, auto... args) {
  char line[256];
  std::snprintf(line, sizeof(line), format, args...);
  return line;
}

std::string Where(int location) {
  return location == kInTaxi ? "in the taxi" : std::string("at ") + kStandLetters[location];
}

std::string DescribeSituation(const TabularSolveOptions& options, const GridSituation& shown) {
  std::string text =
      "The passenger " + Where(shown.passenger) + ", bound for " + kStandLetters[shown.destination];
  if (options.game.game == Game::kThreePassengers) {
    text += ", " + std::to_string(shown.delivered) + " delivered";
  }
  return text;
}

// Two pictures look the same when every value prints the same and no action changed.
bool LooksTheSame(const SweepPicture& a, const SweepPicture& b) {
  for (size_t i = 0; i < a.values.size(); ++i) {
    if (a.actions[i] != b.actions[i]) return false;
    if (Printf("%7.2f", a.values[i]) != Printf("%7.2f", b.values[i])) return false;
  }
  return true;
}

void WriteSweeps(const TabularSolveOptions& options, const TabularSolveResult& result,
                 std::ostream& out) {
  out << "\nValue iteration sweep by sweep. " << DescribeSituation(options, *options.record_sweeps)
      << ": V_k and the greedy action of V_k in each cell\n";
  const SweepPicture* shown = nullptr;
  int unchanged_from = 0;
  const auto close_unchanged = [&](int last) {
    if (unchanged_from == 0) return;
    out << (unchanged_from == last
                ? "\nSweep " + std::to_string(last)
                : "\nSweeps " + std::to_string(unchanged_from) + "-" + std::to_string(last))
        << ": no visible change\n";
    unchanged_from = 0;
  };
  for (const SweepPicture& picture : result.sweep_pictures) {
    if (shown != nullptr && LooksTheSame(*shown, picture)) {
      if (unchanged_from == 0) unchanged_from = picture.sweep;
      continue;
    }
    close_unchanged(picture.sweep - 1);
    out << "\nAfter sweep " << picture.sweep << ":\n";
    DrawValueGrid(picture.values, picture.actions, out);
    shown = &picture;
  }
  if (!result.sweep_pictures.empty()) close_unchanged(result.sweep_pictures.back().sweep);
}

void WritePicture(const TabularSolveOptions& options, const TabularSolveResult& result,
                  const GridSituation& shown, std::ostream& out) {
  out << "\n"
      << DescribeSituation(options, shown) << ": " << (LearnsQ(options.algorithm) ? "max_a Q" : "V")
      << " and the action in each cell (v ^ > < move, P pickup, D dropoff)\n\n";
  std::vector<double> values;
  std::vector<int> actions;
  for (int row = 0; row < kGridSize; ++row) {
    for (int col = 0; col < kGridSize; ++col) {
      values.push_back(result.values[shown.StateAt(row, col)]);
      actions.push_back(result.policy[shown.StateAt(row, col)]);
    }
  }
  DrawValueGrid(values, actions, out);
  out << "  Stands: R (0,0)  G (0,4)  Y (4,0)  B (4,3); row 0 at the top.\n";
}

void WriteSampledLines(const TabularSolveOptions& options, const TabularSolveResult& result,
                       std::ostream& out) {
  if (result.env_steps) {
    out << "  environment steps     " << *result.env_steps << " (" << *result.episodes
        << " episodes, seed " << options.seed << ")\n";
  }
  out << Printf("  seconds               %.6f (the solver only)\n", result.seconds);
  if (result.value_error) {
    out << Printf(
        "  error against exact V^pi of the '%s' policy: max %.4f, mean %.4f over %d visited "
        "states\n",
        options.policy.c_str(), result.value_error->max_abs, result.value_error->mean_abs,
        result.value_error->visited_states);
  }
  if (result.steps_to_solve) {
    if (*result.steps_to_solve >= 0) {
      out << Printf("  solved after          %lld steps, %.6f s (checked exactly every %lld)\n",
                    static_cast<long long>(*result.steps_to_solve), *result.seconds_to_solve,
                    static_cast<long long>(options.check_interval));
    } else {
      out << Printf("  not solved within the budget; best gap %.4f over %lld checks\n",
                    *result.best_gap, static_cast<long long>(*result.checks));
    }
  }
}

}  // namespace

void DrawValueGrid(std::span<const double> values, std::span<const int> actions,
                   std::ostream& out) {
  const std::string border = "+" + std::string(kGridSize * 8 - 1, '-') + "+";
  out << "  " << border << "   " << kMap[0] << "\n";
  for (int row = 0; row < kGridSize; ++row) {
    std::string value_line = "|";
    std::string action_line(kMap[1 + row]);
    for (int col = 0; col < kGridSize; ++col) {
      value_line += Printf("%7.2f", values[row * kGridSize + col]);
      value_line += CanMove(row, col, kEast) ? ' ' : '|';
      action_line[2 * col + 1] = ActionSymbol(actions[row * kGridSize + col]);
    }
    out << "  " << value_line << "   " << action_line << "\n";
  }
  out << "  " << border << "   " << kMap[6] << "\n";
}

void WriteSolveText(const TabularSolveOptions& options, const TabularSolveResult& result,
                    const GridSituation& shown, std::ostream& out) {
  out << TabularAlgorithmName(options.algorithm) << " on " << options.game.Describe() << ", gamma "
      << ShortNumber(options.gamma) << "\n";
  if (result.iterations) out << "  iterations            " << *result.iterations << "\n";
  if (result.converged && !*result.converged) {
    out << "  converged             no: stopped at --max-iterations " << *result.iterations
        << "; these are V_" << *result.iterations << " and their greedy policy\n";
  }
  if (result.sweeps) out << "  sweeps                " << *result.sweeps << "\n";
  if (result.bellman_residual) {
    out << Printf("  Bellman residual      %.3g\n", *result.bellman_residual);
  }
  WriteSampledLines(options, result, out);
  // A gap of a few ulps either way is rounding; do not print it as -0.0000.
  const double gap = std::abs(result.score.gap) < 1e-9 ? 0.0 : result.score.gap;
  out << Printf(
      "  %s policy: score %.4f (optimal %.4f, gap %.4f), optimal actions in %.1f%% of %zu "
      "reachable states: %s\n",
      IsEvaluator(options.algorithm) ? "evaluated" : "greedy", result.score.score,
      result.score.optimal_score, gap, 100.0 * result.score.optimal_action_share,
      result.reachable_states,
      result.score.solved ? "solved"
                          : ("not solved (gap " + Printf("%.4f", gap) + ", solved below " +
                             ShortNumber(kSolvedGap) + ")")
                                .c_str());
  if (options.record_sweeps) WriteSweeps(options, result, out);
  WritePicture(options, result, shown, out);
}

void WriteSolveJson(const TabularSolveOptions& options, const TabularSolveResult& result,
                    std::ostream& out) {
  nlohmann::ordered_json json;
  json["algorithm"] = TabularAlgorithmName(options.algorithm);
  json["game"] = GameName(options.game.game);
  json["rainy"] = options.game.rainy()
                      ? nlohmann::ordered_json(options.game.move_success_probability)
                      : nlohmann::ordered_json(nullptr);
  json["gamma"] = options.gamma;
  if (!IsModelBased(options.algorithm)) json["seed"] = options.seed;
  if (result.iterations) json["iterations"] = *result.iterations;
  if (result.converged) json["converged"] = *result.converged;
  if (result.sweeps) json["sweeps"] = *result.sweeps;
  if (result.env_steps) json["env_steps"] = *result.env_steps;
  if (result.episodes) json["episodes"] = *result.episodes;
  json["seconds"] = result.seconds;
  json["score"] = result.score.score;
  json["optimal_score"] = result.score.optimal_score;
  json["gap"] = result.score.gap;
  json["optimal_action_share"] = result.score.optimal_action_share;
  json["solved"] = result.score.solved;
  if (result.bellman_residual) json["bellman_residual"] = *result.bellman_residual;
  if (result.checks) json["checks"] = *result.checks;
  if (result.steps_to_solve) {
    const bool solved = *result.steps_to_solve >= 0;
    json["steps_to_solve"] = solved ? nlohmann::ordered_json(*result.steps_to_solve) : nullptr;
    json["seconds_to_solve"] = solved ? nlohmann::ordered_json(*result.seconds_to_solve) : nullptr;
  }
  if (result.best_gap) json["best_gap"] = *result.best_gap;
  if (IsEvaluator(options.algorithm)) json["policy"] = options.policy;
  if (result.value_error) {
    json["value_error_max"] = result.value_error->max_abs;
    json["value_error_mean"] = result.value_error->mean_abs;
    json["visited_states"] = result.value_error->visited_states;
  }
  if (options.record_sweeps) {
    const GridSituation& situation = *options.record_sweeps;
    json["situation"] = {{"passenger", situation.passenger},
                         {"destination", situation.destination},
                         {"delivered", situation.delivered}};
    nlohmann::ordered_json sweeps = nlohmann::ordered_json::array();
    for (const SweepPicture& picture : result.sweep_pictures) {
      sweeps.push_back(
          {{"sweep", picture.sweep}, {"values", picture.values}, {"actions", picture.actions}});
    }
    json["sweeps_shown"] = std::move(sweeps);
  }
  out << JsonText(json) << "\n";
}

}  // namespace taxirl
