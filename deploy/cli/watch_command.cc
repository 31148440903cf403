// taxi watch: shows a saved agent driving, one step at a time. On a terminal each frame
// replaces the last (in colour unless NO_COLOR); otherwise the frames follow each other as
// plain text, so the output can be piped or read by a test.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <span>
#include <string>
#include <thread>

#include "common/actor_critic_net.h"
#include "common/checkpoint.h"
#include "common/checkpoint_network.h"
#include "common/cli.h"
#include "common/random.h"
#include "common/render.h"
#include "common/taxi_world.h"
#include "deploy/cli/commands.h"

namespace taxirl::commands {
namespace {

enum class WatchedPolicy { kGreedy, kStochastic };

// The escape codes that move the cursor home and clear the screen.
constexpr const char* kClearScreen = "\x1b[H\x1b[2J";

}  // namespace

int Watch(int argc, const char* const* argv) {
  CLI::App app("Show a saved agent driving the taxi, one step at a time.", argv[0]);
  bool quiet = false;
  std::string checkpoint_path;
  int episodes = 1;
  uint64_t seed = 1;
  int delay_ms = 300;
  bool greedy_flag = false;
  bool stochastic_flag = false;
  cli::AddStandardOptions(&app, &quiet);
  app.add_option("--checkpoint", checkpoint_path, "Checkpoint file written by taxi train")
      ->required();
  app.add_option("--episodes", episodes, "Episodes to show")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--seed", seed, "Seed of the start states (and of the stochastic policy)")
      ->capture_default_str();
  app.add_option("--delay-ms", delay_ms, "Pause after each frame, in milliseconds (0: none)")
      ->check(CLI::Range(0, 60'000))
      ->capture_default_str();
  CLI::Option* greedy_option =
      app.add_flag("--greedy", greedy_flag, "Take the most likely allowed action (the default)");
  CLI::Option* stochastic_option = app.add_flag("--stochastic", stochastic_flag,
                                                "Draw each action from the policy's probabilities");
  greedy_option->excludes(stochastic_option);
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  cli::PrintEffectiveOptions(app, quiet);
  const WatchedPolicy policy =
      stochastic_flag ? WatchedPolicy::kStochastic : WatchedPolicy::kGreedy;

  Result<Checkpoint> checkpoint = LoadCheckpoint(checkpoint_path);
  if (!checkpoint.ok()) {
    std::cerr << argv[0] << ": error: " << checkpoint.status().message() << "\n";
    return cli::kExitFailure;
  }
  const std::unique_ptr<ActorCriticNet> net = NetworkFromCheckpoint(*checkpoint);
  const Game game = checkpoint->game.game;
  const ColorMode color = DetectColorMode(stdout);
  const std::chrono::milliseconds delay(delay_ms);
  auto show = [&](const std::string& frame) {
    std::cout << (color == ColorMode::kAnsi ? kClearScreen : "\n") << frame;
    std::cout.flush();
    if (delay_ms > 0) std::this_thread::sleep_for(delay);
  };

  std::cout << "checkpoint " << checkpoint_path << ": " << AlgorithmName(checkpoint->algorithm)
            << " on " << checkpoint->game.Describe() << ", " << checkpoint->shape.Describe() << ", "
            << (policy == WatchedPolicy::kGreedy ? "greedy" : "stochastic") << " policy\n";
  TaxiWorld world(checkpoint->game);
  Rng action_rng(Rng::DeriveSeed(seed, 1));
  double total_return = 0.0;
  for (int episode = 0; episode < episodes; ++episode) {
    Observation observation = episode == 0 ? world.Reset(seed) : world.Reset();
    int state = observation.state;
    FrameInfo info;
    const std::string title =
        "episode " + std::to_string(episode + 1) + " of " + std::to_string(episodes) + "\n";
    show(title + RenderFrame(game, state, info, color));
    bool terminated = false;
    while (true) {
      net->ForwardAt(0, state);
      const ActionMask mask = PolicyMask(state, checkpoint->masking);
      int action = 0;
      if (policy == WatchedPolicy::kGreedy) {
        action = GreedyAction(net->output(0), mask);
      } else {
        float probabilities[kNumActions];
        MaskedSoftmax(net->output(0), mask, probabilities);
        action = SampleAction(probabilities, &action_rng);
      }
      const StepResult step = world.Step(action);
      state = step.state;
      ++info.steps;
      info.last_action = action;
      info.last_reward = step.reward;
      info.total_return += step.reward;
      show(title + RenderFrame(game, state, info, color));
      if (step.terminated || step.truncated) {
        terminated = step.terminated;
        break;
      }
    }
    total_return += info.total_return;
    std::cout << "episode " << episode + 1 << ": return " << info.total_return << " in "
              << info.steps << " steps, "
              << (terminated ? "delivered" : "truncated by the time limit") << "\n";
  }
  std::cout << "mean return over " << episodes << " episode" << (episodes == 1 ? "" : "s") << ": "
            << total_return / episodes << "\n";
  std::cout.flush();
  return std::cout ? cli::kExitOk : cli::kExitFailure;
}

}  // namespace taxirl::commands
