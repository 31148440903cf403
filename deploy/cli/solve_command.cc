// taxi solve: runs one tabular algorithm in-process and reports it (SPEC 5 and 7). The
// command maps its flags onto TabularSolveOptions, calls SolveTabular (learner/), writes
// the CSV files and prints the report.
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "common/cli/cli.h"
#include "deploy/cli/commands.h"
#include "learner/tabular/policy_csv.h"
#include "learner/tabular/solve_report.h"
#include "learner/tabular/tabular_solve.h"

namespace taxirl::commands {
namespace {

const std::vector<std::pair<std::string, Schedule::Kind>> kScheduleKinds = {
    {"constant", Schedule::Kind::kConstant},
    {"linear", Schedule::Kind::kLinear},
    {"exponential", Schedule::Kind::kExponential},
};

// What the command line sets beside the options of the run itself.
struct SolveOutput {
  bool json = false;
  std::string out;    // the state table
  std::string out_q;  // the Q table
  bool show_sweeps = false;
  GridSituation shown;
};

// The usage error of this command, as cli::Parse prints them.
int UsageError(const char* program, const std::string& message) {
  std::cerr << program << ": error: " << message << "\n"
            << "Run '" << program << " --help' for the options and what they accept.\n";
  return cli::kExitUsage;
}

int Failure(const char* program, const std::string& message) {
  std::cerr << program << ": error: " << message << "\n";
  return cli::kExitFailure;
}

void AddRunOptions(CLI::App* app, TabularSolveOptions* options) {
  cli::AddGameOptions(app, &options->game);
  const cli::HelpGroup group(app, "Algorithm");
  cli::AddChoiceOption(app, "--algo", TabularAlgorithmNames(), &options->algorithm,
                       "value-iteration, policy-iteration, modified-policy-iteration (on the "
                       "model); direct-evaluation, td (evaluate --policy from samples); "
                       "q-learning, sarsa, expected-sarsa (control from samples)")
      ->required();
  app->add_option("--gamma", options->gamma,
                  "Discount in (0, 1]; 1 only where the policy ends every episode")
      ->capture_default_str();
  app->add_option("--seed", options->seed, "Seed of the game and of the learner's draws")
      ->capture_default_str();
  // Model-based.
  app->add_option("--tolerance", options->tolerance,
                  "Model-based: stop when a sweep changes V by less than this (>= 0)")
      ->capture_default_str();
  app->add_option("--max-iterations", options->max_iterations,
                  "Model-based: iteration cap (0: the algorithm's own); value-iteration "
                  "reports V_k of the last sweep, not converged")
      ->capture_default_str();
  cli::AddChoiceOption(app, "--evaluation",
                       {{"exact", PolicyEvaluationMethod::kExact},
                        {"iterative", PolicyEvaluationMethod::kIterative}},
                       &options->evaluation,
                       "policy-iteration: evaluate by a sparse linear solve or by sweeps");
  app->add_option("--evaluation-sweeps", options->evaluation_sweeps,
                  "modified-policy-iteration: partial-evaluation sweeps per improvement (>= 0)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  // Evaluators.
  app->add_option("--policy", options->policy,
                  "direct-evaluation, td: optimal, random, or a CSV file with state,action")
      ->capture_default_str();
  app->add_option("--episodes", options->episodes, "direct-evaluation: episodes to average over")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cli::AddChoiceOption(
      app, "--starts",
      {{"all", EvaluationStarts::kAllReachable}, {"game", EvaluationStarts::kGame}},
      &options->starts,
      "direct-evaluation, td: episodes start in any reachable state (all) or as "
      "the game does (game)");
}

void AddSampledLearnerOptions(CLI::App* app, TabularSolveOptions* options) {
  const cli::HelpGroup group(app, "Sampled learners (td, q-learning, sarsa, expected-sarsa)");
  app->add_option("--max-steps", options->max_steps,
                  "td and control: budget of environment steps (default 2000000)")
      ->check(CLI::PositiveNumber);
  app->add_option("--alpha", options->alpha,
                  "Step size at the start, in (0, 1] (default 0.1; td: 0.2, linear)")
      ->check(CLI::Range(0.0, 1.0));
  app->add_option("--alpha-final", options->alpha_final,
                  "Step size at the end of the budget (default: alpha/100 unless constant)")
      ->check(CLI::Range(0.0, 1.0));
  app->add_option_function<std::string>(
         "--alpha-schedule",
         [options](const std::string& value) {
           for (const auto& [name, kind] : kScheduleKinds) {
             if (name == value) options->alpha_schedule = kind;
           }
         },
         "constant, linear or exponential (default constant; td: linear)")
      ->transform(cli::ChoiceOf({"constant", "linear", "exponential"}));
  app->add_option("--epsilon", options->epsilon,
                  "control: exploration rate at the start, in [0, 1]")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app->add_option("--epsilon-final", options->epsilon_final,
                  "control: exploration rate at the end (default: epsilon/100 unless constant)")
      ->check(CLI::Range(0.0, 1.0));
  cli::AddChoiceOption(app, "--epsilon-schedule", kScheduleKinds, &options->epsilon_schedule,
                       "control: constant, linear or exponential");
  app->add_option("--check-interval", options->check_interval,
                  "control: score the greedy policy exactly every this many steps")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app->add_flag_callback(
      "--keep-going", [options] { options->stop_when_solved = false; },
      "control: use the whole budget instead of stopping when solved");
  app->add_option("--initial-q", options->initial_q, "control: the value every Q(s, a) starts at")
      ->capture_default_str();
}

void AddOutputOptions(CLI::App* app, SolveOutput* output) {
  const cli::HelpGroup group(app, cli::kOutputGroup);
  app->add_flag("--json", output->json, "Print one JSON object on stdout instead of the report");
  app->add_option("--out", output->out,
                  "Write state,row,col,passenger,destination,delivered,value,action for every "
                  "state to this CSV file");
  app->add_option("--out-q", output->out_q,
                  "Write state, its fields and the six Q values for every state to this CSV "
                  "file (the Q learners' own; otherwise backed up from V through the model)");
  app->add_flag("--show-sweeps", output->show_sweeps,
                "value-iteration: draw V_k and its greedy policy for the shown situation after "
                "each sweep that changes the picture (JSON: sweeps_shown, every sweep)");
  const std::vector<std::pair<std::string, int>> locations = {
      {"R", 0}, {"G", 1}, {"Y", 2}, {"B", 3}, {"taxi", kInTaxi}};
  cli::AddChoiceOption(app, "--show-passenger", locations, &output->shown.passenger,
                       "Picture: where the passenger is (R, G, Y, B or taxi)");
  cli::AddChoiceOption(
      app, "--show-destination",
      std::vector<std::pair<std::string, int>>(locations.begin(), locations.end() - 1),
      &output->shown.destination, "Picture: the passenger's destination");
  app->add_option("--show-delivered", output->shown.delivered,
                  "Picture, three passengers: passengers already delivered (0, 1 or 2)")
      ->capture_default_str();
}

Status WriteTables(const SolveOutput& output, const TabularSolveResult& result) {
  if (!output.out.empty()) {
    if (Status s = WriteStateTableCsv(output.out, result.values, result.policy); !s.ok()) {
      return Status::IoError("--out: " + s.message());
    }
  }
  if (!output.out_q.empty()) {
    if (Status s = WriteQTableCsv(output.out_q, result.q); !s.ok()) {
      return Status::IoError("--out-q: " + s.message());
    }
  }
  return Status::Ok();
}

}  // namespace

int Solve(int argc, const char* const* argv) {
  CLI::App app("Run a tabular algorithm in-process and report it with exact scores.", argv[0]);
  bool quiet = false;
  TabularSolveOptions options;
  SolveOutput output;
  cli::AddStandardOptions(&app, &quiet);
  AddRunOptions(&app, &options);
  AddSampledLearnerOptions(&app, &options);
  AddOutputOptions(&app, &output);
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;

  // Checks that name the option and what it accepts.
  if (Status status = output.shown.Validate(options.game, "--show-"); !status.ok()) {
    return UsageError(argv[0], status.message());
  }
  if (output.show_sweeps) options.record_sweeps = output.shown;
  if (Status status = options.Validate(); !status.ok()) {
    return UsageError(argv[0], "--" + status.message());
  }
  if (IsEvaluator(options.algorithm) && options.policy != "optimal" && options.policy != "random") {
    Result<std::vector<int>> actions = ReadPolicyCsv(options.policy, options.game.num_states());
    if (!actions.ok()) return UsageError(argv[0], "--policy: " + actions.status().message());
    options.policy_actions = std::move(actions).value();
  }
  cli::PrintEffectiveOptions(app, quiet);

  Result<TabularSolveResult> result = SolveTabular(options);
  if (!result.ok()) {
    if (result.status().code() == Status::Code::kInvalidArgument) {
      return UsageError(argv[0], result.status().message());
    }
    return Failure(argv[0], result.status().message());
  }
  if (Status status = WriteTables(output, *result); !status.ok()) {
    return Failure(argv[0], status.message());
  }
  if (output.json) {
    WriteSolveJson(options, *result, std::cout);
  } else {
    WriteSolveText(options, *result, output.shown, std::cout);
  }
  std::cout.flush();
  return std::cout ? cli::kExitOk : cli::kExitFailure;
}

}  // namespace taxirl::commands
