// taxi train: trains the actor-critic (a3c, a2c) or VPG policy of SPEC 5.
//
// --in-process runs the learning rule and the parameter server in this process, one after
// the other, without sockets: for teaching and for testing the math alone. Without it,
// training is distributed over a learner and worker processes (issue 5).

#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>

#include "common/checkpoint.h"
#include "common/cli.h"
#include "common/train_flags.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/launcher.h"
#include "learner/parameter_server.h"
#include "worker/actor_critic.h"
#include "worker/vpg.h"

namespace taxirl::commands {

namespace {

using Clock = std::chrono::steady_clock;

// Progress lines go to stderr at exact checks, at most this often.
constexpr double kProgressSeconds = 1.0;

struct TrainReport {
  TrainingCounters counters;
  PolicyScore score;
  double seconds = 0.0;
};

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The in-process loop: copy the weights, compute a gradient, apply it; an exact check of
// the greedy policy every eval_interval updates; stop when solved or at a limit.
template <typename Rule>
TrainReport RunInProcess(const TrainOptions& options, Rule* rule, ParameterServer* server) {
  TrainReport report;
  RolloutGradient update;
  int64_t reported_steps = 0, reported_episodes = 0;
  double reported_returns = 0.0, last_progress = 0.0;
  bool printed = false;
  const Clock::time_point start = Clock::now();
  while (true) {
    const int64_t version = server->CopyWeights(rule->weights_buffer());
    rule->ComputeGradient(*rule->weights_buffer(), &update);
    const ApplyResult applied = server->Apply(update, version);
    if (!applied.accepted()) {
      // In one process nothing is stale: only a diverged (non-finite) gradient lands here.
      std::cerr << "taxi train: update rejected: " << applied.reason << "\n";
    }
    const TrainingCounters counters = server->counters();
    const bool step_limit = options.max_steps > 0 && counters.env_steps >= options.max_steps;
    const bool time_limit = options.max_seconds > 0 && SecondsSince(start) >= options.max_seconds;
    const bool check = counters.updates % options.eval_interval == 0 || step_limit || time_limit;
    if (!check) continue;

    report.score = server->Evaluate();
    const double elapsed = SecondsSince(start);
    if (!printed || elapsed - last_progress >= kProgressSeconds || report.score.solved ||
        step_limit || time_limit) {
      const int64_t episodes = counters.episodes - reported_episodes;
      const double sampled =
          episodes > 0 ? (counters.episode_return_sum - reported_returns) / episodes : 0.0;
      std::fprintf(stderr,
                   "steps %lld  steps/s %.0f  episodes %lld  sampled return %.2f  score %.3f  "
                   "gap %.3f\n",
                   static_cast<long long>(counters.env_steps),
                   (counters.env_steps - reported_steps) / std::max(elapsed - last_progress, 1e-9),
                   static_cast<long long>(counters.episodes), sampled, report.score.score,
                   report.score.gap);
      reported_steps = counters.env_steps;
      reported_episodes = counters.episodes;
      reported_returns = counters.episode_return_sum;
      last_progress = elapsed;
      printed = true;
    }
    if ((report.score.solved && options.stop_when_solved == StopWhenSolved::kYes) || step_limit ||
        time_limit) {
      break;
    }
  }
  report.seconds = SecondsSince(start);
  report.counters = server->counters();
  return report;
}

void PrintReport(const TrainOptions& options, const TrainReport& report, bool json) {
  const double steps_per_second =
      report.seconds > 0 ? report.counters.env_steps / report.seconds : 0.0;
  const std::string algorithm(AlgorithmName(options.algorithm));
  const std::string game(GameName(options.game.game));
  if (json) {
    std::string checkpoint = "null";
    if (!options.checkpoint.empty()) {
      checkpoint = "\"";
      for (char c : options.checkpoint) {
        if (c == '"' || c == '\\') checkpoint += '\\';
        checkpoint += c;
      }
      checkpoint += '"';
    }
    std::printf(
        "{\"algorithm\":\"%s\",\"game\":\"%s\",\"gamma\":%.12g,\"seed\":%llu,"
        "\"env_steps\":%lld,\"updates\":%lld,\"seconds\":%.6f,\"score\":%.12g,"
        "\"optimal_score\":%.12g,\"gap\":%.12g,\"optimal_action_share\":%.12g,"
        "\"solved\":%s,\"steps_per_second\":%.1f,\"checkpoint\":%s}\n",
        algorithm.c_str(), game.c_str(), options.gamma,
        static_cast<unsigned long long>(options.seed),
        static_cast<long long>(report.counters.env_steps),
        static_cast<long long>(report.counters.updates), report.seconds, report.score.score,
        report.score.optimal_score, report.score.gap, report.score.optimal_action_share,
        report.score.solved ? "true" : "false", steps_per_second, checkpoint.c_str());
    return;
  }
  std::printf("%s on %s (gamma %g, seed %llu, in process)\n", algorithm.c_str(),
              options.game.Describe().c_str(), options.gamma,
              static_cast<unsigned long long>(options.seed));
  std::printf("  env steps             %lld (%.0f per second)\n",
              static_cast<long long>(report.counters.env_steps), steps_per_second);
  std::printf("  updates               %lld\n", static_cast<long long>(report.counters.updates));
  std::printf("  seconds               %.3f\n", report.seconds);
  std::printf("  score (greedy, exact) %.4f\n", report.score.score);
  std::printf("  optimal score         %.4f\n", report.score.optimal_score);
  std::printf("  gap                   %.4f\n", report.score.gap);
  std::printf("  optimal-action share  %.4f\n", report.score.optimal_action_share);
  std::printf("  solved                %s\n", report.score.solved ? "yes" : "no");
}

int TrainInProcess(const TrainOptions& options, bool json) {
  ParameterServer server(ParameterServerOptions::From(options));
  const NetworkShape shape = options.network_shape();
  TrainReport report;
  if (options.algorithm == Algorithm::kVpg) {
    Vpg rule(VpgOptionsFrom(options), shape, options.game, options.seed);
    report = RunInProcess(options, &rule, &server);
  } else {
    ActorCritic rule(ActorCriticOptionsFrom(options), shape, options.game, options.seed);
    report = RunInProcess(options, &rule, &server);
  }
  if (!options.checkpoint.empty()) {
    ParameterServerState state = server.SaveState();
    const TrainingCounters& c = state.counters;
    const Checkpoint checkpoint =
        MakeCheckpoint(options, std::move(state.weights), std::move(state.optimizer_state),
                       state.optimizer_steps, state.version,
                       {.env_steps = c.env_steps,
                        .episodes = c.episodes,
                        .updates = c.updates,
                        .rejected_stale = c.rejected_stale,
                        .rejected_invalid = c.rejected_invalid,
                        .episode_return_sum = c.episode_return_sum,
                        .seconds = report.seconds});
    // `auto`: in this namespace `Status` also names the `taxi status` command.
    if (const auto saved = SaveCheckpoint(checkpoint, options.checkpoint); !saved.ok()) {
      std::cerr << "taxi train: error: " << saved.message() << "\n";
      return cli::kExitFailure;
    }
  }
  PrintReport(options, report, json);
  std::fflush(stdout);
  return cli::kExitOk;
}

// Distributed training: a learner and `workers` worker processes on loopback (issue 5).
int TrainDistributed(const TrainOptions& options, launcher::LaunchOptions launch) {
  return launcher::RunDistributed(options, launch);
}

}  // namespace

int Train(int argc, const char* const* argv) {
  CLI::App app("Train a policy-gradient agent (a3c, a2c or vpg) and score it exactly.", argv[0]);
  bool quiet = false;
  bool json = false;
  bool in_process = false;
  int workers = 2;
  TrainOptions options;
  cli::AddStandardOptions(&app, &quiet);
  AddTrainOptions(&app, &options);
  app.add_flag("--in-process", in_process,
               "Run the learning rule and the optimiser in this process, without sockets");
  app.add_option("--workers", workers, "Worker processes (distributed training), 1 to 256")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_flag("--json", json, "End with one JSON object on stdout instead of the report");
  launcher::LaunchOptions launch;
  app.add_option("--http", launch.http,
                 "Distributed: the learner serves its live dashboard at ADDRESS:PORT "
                 "(loopback, e.g. 127.0.0.1:8080; port 0 picks a free one)");
  app.add_flag("--http-public", launch.http_public,
               "Allow --http on a non-loopback address (needs the learner's CURVE)");
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  if (in_process && !launch.http.empty()) {
    std::cerr << argv[0] << ": error: --http: the dashboard is served by the learner; required "
              << "distributed training, got --in-process\n";
    return cli::kExitUsage;
  }
  if (Status status = options.Validate(); !status.ok()) {
    std::cerr << argv[0] << ": error: " << status.message() << "\n";
    return cli::kExitUsage;
  }
  cli::PrintEffectiveOptions(app, quiet);
  launch.workers = workers;
  launch.json = json;
  if (!in_process) return TrainDistributed(options, launch);
  return TrainInProcess(options, json);
}

}  // namespace taxirl::commands
