#include "common/cli/program_variables.h"

#include <algorithm>
#include <string>

#include "common/cli/cli_environment.h"

namespace taxirl {
namespace {

// Every long option of taxi's commands, taxi-learner and taxi-worker (their
// --print-config), sorted. A new option goes here too; the test says so if it does not.
constexpr std::string_view kOptionNames[] = {
    "a2c-deadline-ms",
    "a2c-envs",
    "a2c-steps",
    "activation",
    "actor-envs",
    "adam-beta1",
    "adam-beta2",
    "adam-epsilon",
    "algo",
    "alpha",
    "alpha-final",
    "bind",
    "c-bar",
    "cannot-learn-seconds",
    "check-interval",
    "checkpoint",
    "checkpoint-interval",
    "connect",
    "cpu",
    "curve-allowed",
    "curve-key",
    "curve-server-key",
    "delay-ms",
    "delivery-reward",
    "encoding",
    "entropy-beta",
    "episodes",
    "epsilon",
    "epsilon-final",
    "epsilon-schedule",
    "eval-interval",
    "evaluation",
    "evaluation-sweeps",
    "force",
    "format",
    "gae-lambda",
    "game",
    "gamma",
    "give-up-after",
    "grad-clip",
    "gradient-encoding",
    "greedy",
    "heartbeat-liveness",
    "heartbeat-ms",
    "hidden",
    "http",
    "http-public",
    "id",
    "illegal-reward",
    "in-process",
    "initial-q",
    "insecure",
    "io-threads",
    "json",
    "keep-going",
    "learning-rate",
    "log-level",
    "lr-decay-steps",
    "lr-schedule",
    "masking",
    "max-iterations",
    "max-seconds",
    "max-staleness",
    "max-steps",
    "max-weights-lag",
    "max-workers",
    "metrics",
    "name",
    "nice",
    "optimizer",
    "out",
    "out-q",
    "pin",
    "policy",
    "ppo-clip",
    "ppo-epochs",
    "ppo-minibatches",
    "ppo-normalize",
    "progress-interval",
    "pushes-in-flight",
    "quiet",
    "rainy",
    "resume",
    "reward-scale",
    "rho-bar",
    "rmsprop-alpha",
    "rmsprop-epsilon",
    "rollouts-per-push",
    "run-dir",
    "sample-episodes",
    "sample-seed",
    "seed",
    "seeds",
    "show-delivered",
    "show-destination",
    "show-passenger",
    "show-sweeps",
    "starts",
    "step-reward",
    "stochastic",
    "stop-when-solved",
    "t-max",
    "time-limit",
    "timeout-ms",
    "title",
    "tolerance",
    "unroll",
    "value-coefficient",
    "vpg-baseline",
    "vpg-episodes",
    "worker-nice",
    "workers",
};

// Variables of the build, test and deploy scripts, not options of any program: the build
// (CMake, install-deps.sh), tests/run.sh, the container test, and the compose file's own
// (deploy/.env.example: a host port, the workers' values where the learner has an option
// of the same name).
constexpr std::string_view kScriptVariables[] = {
    "TAXIRL_NATIVE",     "TAXIRL_WERROR",         "TAXIRL_DEPS",
    "TAXIRL_FULL_TEST",  "TAXIRL_CONTAINER_TEST", "TAXIRL_IMAGE",
    "TAXIRL_BASE_IMAGE", "TAXIRL_HTTP_HOST_PORT", "TAXIRL_WORKER_CURVE_KEY",
    "TAXIRL_WORKER_CPU", "TAXIRL_WORKER_JSON",    "TAXIRL_WORKER_LOG_LEVEL"};

}  // namespace

std::span<const std::string_view> ProgramOptionNames() { return kOptionNames; }

bool IsTaxirlVariable(std::string_view variable) {
  if (std::find(std::begin(kScriptVariables), std::end(kScriptVariables), variable) !=
      std::end(kScriptVariables)) {
    return true;
  }
  return std::any_of(std::begin(kOptionNames), std::end(kOptionNames), [&](std::string_view name) {
    return cli::EnvironmentName(std::string(name)) == variable;
  });
}

}  // namespace taxirl
