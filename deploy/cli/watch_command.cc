// taxi watch: shows an agent driving, one step at a time: the network of a checkpoint, or
// a tabular policy from `taxi solve --out`. Beside the map: the policy's action
// probabilities in the current state and its value V(s). `--rainy` lets a dry-trained
// agent drive in the rain. On a terminal each frame replaces the last (in colour unless
// NO_COLOR) and keys pause (space), step (n) and quit (q); otherwise the frames follow each
// other as plain text, so the output can be piped or read by a test.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/base/random.h"
#include "common/cli/cli.h"
#include "common/game/render.h"
#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/policy_source.h"
#include "deploy/cli/raw_terminal.h"
#include "deploy/cli/watched_agent.h"

namespace taxirl::commands {
namespace {

// The escape codes that move the cursor home and clear the screen.
constexpr const char* kClearScreen = "\x1b[H\x1b[2J";
constexpr const char* kKeysLine = "keys: space pause/go on, n one step (paused), q quit\n";

// Where the agent's view of the state goes: beside the map on a terminal, below the frame
// in plain output (so that the map's lines stay whole there).
enum class PanelPlace { kBeside, kBelow };

// The frame with the agent's view of the state: V(s) and the action probabilities.
std::string WithPanel(const std::string& frame, const StateView& view, PanelPlace place) {
  char line[64];
  std::vector<std::string> panel;
  if (view.value) {
    std::snprintf(line, sizeof(line), "V(s) %.2f; the policy here:", *view.value);
  } else {
    std::snprintf(line, sizeof(line), "the policy here:");
  }
  panel.emplace_back(line);
  for (int a = 0; a < kNumActions; ++a) {
    std::snprintf(line, sizeof(line), "  %c %-8s %5.3f%s", ActionSymbol(a),
                  std::string(ActionName(a)).c_str(), view.probabilities[a],
                  a == view.greedy ? "  <- most likely" : "");
    panel.emplace_back(line);
  }
  std::string out;
  if (place == PanelPlace::kBelow) {
    out = frame;
    for (const std::string& text : panel) out += text + "\n";
    return out;
  }
  size_t start = 0;
  for (size_t k = 0; start < frame.size(); ++k) {
    const size_t end = frame.find('\n', start);
    out += frame.substr(start, end - start) + (k < panel.size() ? "    " + panel[k] : "") + "\n";
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

// Between frames on a terminal: waits out the delay, or while paused for a key. Returns
// false when the user quits.
bool WaitForNextStep(std::chrono::milliseconds delay, bool* paused) {
  const auto deadline = std::chrono::steady_clock::now() + delay;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (!*paused && left.count() <= 0) return true;
    const std::optional<char> key = ReadKey(*paused ? std::chrono::milliseconds(-1) : left);
    if (!key) {
      if (!*paused) return true;
      continue;
    }
    if (*key == 'q' || *key == 'Q') return false;
    if (*key == ' ') {
      *paused = !*paused;
      if (*paused) std::cout << "paused: n one step, space go on, q quit\n" << std::flush;
      if (!*paused) return true;
    }
    if ((*key == 'n' || *key == '.') && *paused) return true;
  }
}

// Everything the command line sets.
struct WatchFlags {
  PolicySource source;
  int episodes = 1;
  uint64_t seed = 1;
  int delay_ms = 300;
  bool greedy = false;
  bool stochastic = false;
};

void AddWatchOptions(CLI::App* app, WatchFlags* flags) {
  AddPolicySourceOptions(app, &flags->source, "Drive");
  app->add_option("--episodes", flags->episodes, "Episodes to show")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app->add_option("--seed", flags->seed, "Seed of the start states (and of the stochastic policy)")
      ->capture_default_str();
  app->add_option("--delay-ms", flags->delay_ms,
                  "Pause after each frame, in milliseconds (0: none)")
      ->check(CLI::Range(0, 60'000))
      ->capture_default_str();
  CLI::Option* greedy =
      app->add_flag("--greedy", flags->greedy, "Take the most likely allowed action (the default)");
  CLI::Option* stochastic = app->add_flag("--stochastic", flags->stochastic,
                                          "Draw each action from the policy's probabilities");
  greedy->excludes(stochastic);
}

// Draws the frames of the episodes and, on a terminal, takes the keys.
class Viewer {
 public:
  Viewer(const Watched& watched, const WatchFlags& flags)
      : watched_(watched),
        flags_(flags),
        color_(DetectColorMode(stdout)),
        interactive_(isatty(STDIN_FILENO) && isatty(STDOUT_FILENO)) {}

  // One episode from `start`; false when the user quit during it.
  bool Episode(int number, TaxiWorld* world, int state, Rng* action_rng, double* episode_return) {
    if (interactive_) terminal_.emplace();
    FrameInfo info;
    const std::string title =
        "episode " + std::to_string(number) + " of " + std::to_string(flags_.episodes) + "\n";
    StateView view = watched_.agent(state);
    bool quit = !Show(title, state, info, view);
    bool terminated = false;
    while (!quit) {
      const int action =
          flags_.stochastic ? SampleAction(view.probabilities.data(), action_rng) : view.greedy;
      const StepResult step = world->Step(action);
      state = step.state;
      ++info.steps;
      info.last_action = action;
      info.last_reward = step.reward;
      info.total_return += step.reward;
      view = watched_.agent(state);
      quit = !Show(title, state, info, view);
      if (step.terminated || step.truncated) {
        terminated = step.terminated;
        break;
      }
    }
    terminal_.reset();  // the summary line stays on the normal screen
    *episode_return = info.total_return;
    std::cout << "episode " << number << ": return " << info.total_return << " in " << info.steps
              << " steps, "
              << (quit         ? "stopped"
                  : terminated ? "delivered"
                               : "truncated by the time limit")
              << "\n";
    return !quit;
  }

 private:
  bool Show(const std::string& title, int state, const FrameInfo& info, const StateView& view) {
    std::cout << (color_ == ColorMode::kAnsi ? kClearScreen : "\n") << title
              << WithPanel(RenderFrame(watched_.game.game, state, info, color_), view,
                           interactive_ ? PanelPlace::kBeside : PanelPlace::kBelow)
              << (interactive_ ? kKeysLine : "");
    std::cout.flush();
    const std::chrono::milliseconds delay(flags_.delay_ms);
    if (interactive_) return WaitForNextStep(delay, &paused_);
    if (delay.count() > 0) std::this_thread::sleep_for(delay);
    return true;
  }

  const Watched& watched_;
  const WatchFlags& flags_;
  const ColorMode color_;
  const bool interactive_;
  std::optional<RawTerminal> terminal_;
  bool paused_ = false;
};

}  // namespace

int Watch(int argc, const char* const* argv) {
  CLI::App app("Show an agent driving the taxi, one step at a time.", argv[0]);
  bool quiet = false;
  WatchFlags flags;
  cli::AddStandardOptions(&app, &quiet);
  AddWatchOptions(&app, &flags);
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  if (const std::string error = PolicySourceError(flags.source); !error.empty()) {
    std::cerr << argv[0] << ": error: " << error << "\n";
    return cli::kExitUsage;
  }
  cli::PrintEffectiveOptions(app, quiet);

  Result<Watched> watched = flags.source.checkpoint.empty()
                                ? FromPolicyCsv(flags.source.policy)
                                : FromCheckpoint(flags.source.checkpoint);
  if (!watched.ok()) {
    std::cerr << argv[0] << ": error: " << watched.status().message() << "\n";
    return flags.source.policy.empty() ? cli::kExitFailure : cli::kExitUsage;
  }
  flags.source.ApplyRain(&watched->game);
  std::cout << watched->description << " on " << watched->game.Describe() << ", "
            << (flags.stochastic ? "stochastic" : "greedy") << " policy\n";

  Viewer viewer(*watched, flags);
  TaxiWorld world(watched->game);
  Rng action_rng(Rng::DeriveSeed(flags.seed, 1));
  double total_return = 0.0;
  int shown = 0;
  for (int episode = 0; episode < flags.episodes; ++episode) {
    const int start = (episode == 0 ? world.Reset(flags.seed) : world.Reset()).state;
    double episode_return = 0.0;
    const bool go_on = viewer.Episode(episode + 1, &world, start, &action_rng, &episode_return);
    total_return += episode_return;
    ++shown;
    if (!go_on) break;
  }
  std::cout << "mean return over " << shown << " episode" << (shown == 1 ? "" : "s") << ": "
            << total_return / shown << "\n";
  std::cout.flush();
  return std::cout ? cli::kExitOk : cli::kExitFailure;
}

}  // namespace taxirl::commands
