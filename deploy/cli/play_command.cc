// taxi play: a person drives the taxi in the terminal: the game loop and its screen. The
// keys are play_keys.h, the terminal's size and resizes play_screen.h.
//
// The terminal goes to raw-ish mode (no line buffering, no echo) on the alternate screen,
// and is put back on every way out: return, Q, end of input, and the signals that end a
// program (SIGINT from Ctrl-C, SIGTERM, SIGHUP, SIGQUIT).
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <string_view>

#include "common/base/format.h"
#include "common/cli/cli.h"
#include "common/game/render.h"
#include "common/game/taxi_world.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/play_keys.h"
#include "deploy/cli/play_screen.h"
#include "deploy/cli/raw_terminal.h"

namespace taxirl::commands {
namespace {

constexpr const char* kClearScreen = "\x1b[H\x1b[J";

std::string_view DirectionName(int move) {
  switch (move) {
    case kSouth:
      return "south";
    case kNorth:
      return "north";
    case kEast:
      return "east";
    default:
      return "west";
  }
}

// What a move did when it did not go as asked: a wall in the way, or a slip in the rain.
std::string DescribeMove(const TaxiState& before, const TaxiState& after, int move, bool rainy) {
  constexpr int kRowStep[] = {1, -1, 0, 0};
  constexpr int kColStep[] = {0, 0, 1, -1};
  const int row = before.row + kRowStep[move];
  const int col = before.col + kColStep[move];
  const bool open = row >= 0 && row < kGridSize && col >= 0 && col < kGridSize &&
                    CanMove(before.row, before.col, move);
  const bool went_as_asked =
      after.row == (open ? row : before.row) && after.col == (open ? col : before.col);
  if (went_as_asked) {
    return open ? "" : "Bump! A wall is in the way " + std::string(DirectionName(move)) + ".";
  }
  if (!rainy) return "";
  if (after.row == before.row && after.col == before.col) {
    return "The taxi slipped in the rain and bumped into a wall.";
  }
  for (int slip = 0; slip < 4; ++slip) {
    if (after.row == before.row + kRowStep[slip] && after.col == before.col + kColStep[slip]) {
      return "The taxi slipped in the rain: it went " + std::string(DirectionName(slip)) +
             " instead of " + std::string(DirectionName(move)) + ".";
    }
  }
  return "The taxi slipped in the rain.";
}

// One game after another, until the player quits.
class Session {
 public:
  Session(const GameConfig& config, uint64_t seed, ColorMode color)
      : config_(config), seed_(seed), color_(color), world_(config) {
    world_.Reset(seed);
  }

  // Reads keys until Quit or the end of input, redrawing after each key that changes
  // something and after each resize of the terminal.
  void Run() {
    const ResizeWatch resize_watch;
    PlayKeyDecoder decoder;
    Draw();
    unsigned char buffer[64];
    for (;;) {
      const ResizeWatch::Event event = resize_watch.WaitForKeys();
      if (event == ResizeWatch::Event::kResized) {
        Draw();
        continue;
      }
      if (event == ResizeWatch::Event::kClosed) return;  // the terminal went away
      const ssize_t n = read(STDIN_FILENO, buffer, sizeof(buffer));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return;
      for (ssize_t i = 0; i < n; ++i) {
        const PlayKey key = decoder.Feed(buffer[i]);
        if (key.command == PlayCommand::kQuit) return;
        if (Handle(key)) Draw();
      }
    }
  }

  int games() const { return games_; }
  double best_score() const { return best_score_; }
  bool any_finished() const { return finished_games_ > 0; }

 private:
  // Returns true when the screen must be redrawn.
  bool Handle(const PlayKey& key) {
    switch (key.command) {
      case PlayCommand::kNewGame:
        world_.Reset();
        info_ = FrameInfo{};
        event_.clear();
        over_message_.clear();
        ++games_;
        return true;
      case PlayCommand::kMove:
      case PlayCommand::kPickup:
      case PlayCommand::kDropoff: {
        if (!over_message_.empty()) return false;  // the episode ended: r or q
        const TaxiState before = DecodeState(world_.state());
        const StepResult r = world_.Step(key.action);
        event_ = key.command == PlayCommand::kMove
                     ? DescribeMove(before, DecodeState(r.state), key.action, config_.rainy())
                     : "";
        info_.steps = world_.elapsed_steps();
        info_.last_action = key.action;
        info_.last_reward = r.reward;
        info_.total_return += r.reward;
        if (r.terminated || r.truncated) {
          over_message_ = std::string(r.terminated ? "All delivered!" : "Time is up.") +
                          " Final score " + RoundedNumber(info_.total_return) + " in " +
                          std::to_string(info_.steps) + " steps. r: new game, q: quit.";
          best_score_ =
              finished_games_ == 0 ? info_.total_return : std::max(best_score_, info_.total_return);
          ++finished_games_;
        }
        return true;
      }
      case PlayCommand::kNone:
      case PlayCommand::kQuit:
        return false;
    }
    return false;
  }

  void Draw() const {
    std::string screen = kClearScreen;
    const std::optional<ScreenSize> size = TerminalSize();
    // The board needs its lines; a smaller terminal gets a message instead of a board that
    // scrolls away.
    if (const std::string too_small = size ? TooSmallMessage(*size) : ""; !too_small.empty()) {
      WriteScreen(screen + too_small);
      return;
    }
    const bool wide = !size || size->columns >= std::string_view(kPlayKeysLine).size();
    screen += "taxi play: " + config_.Describe() + "\n";
    screen += "Game " + std::to_string(games_) + " (seed " + std::to_string(seed_) + ")   Score " +
              RoundedNumber(info_.total_return) + "   Steps " + std::to_string(info_.steps) +
              " of " + std::to_string(config_.time_limit) + "\n";
    screen += RenderFrame(config_.game, world_.state(), info_, color_);
    screen += std::string(wide ? kPlayKeysLine : kPlayKeysShortLine) + "\n";
    screen += event_ + "\n";
    if (!over_message_.empty()) screen += over_message_ + "\n";
    WriteScreen(screen);
  }

  GameConfig config_;
  uint64_t seed_;
  ColorMode color_;
  TaxiWorld world_;
  FrameInfo info_;
  std::string over_message_;  // non-empty once the episode has ended
  std::string event_;         // what the last move did, when it is worth saying
  int games_ = 1;
  int finished_games_ = 0;
  double best_score_ = 0;
};

}  // namespace

int Play(int argc, const char* const* argv) {
  CLI::App app("Drive the taxi yourself in the terminal.\n" + std::string(kPlayKeysLine), argv[0]);
  bool quiet = false;
  GameConfig game;
  uint64_t seed = 0;
  cli::AddStandardOptions(&app, &quiet);
  cli::AddGameOptions(&app, &game);
  CLI::Option* seed_option =
      app.add_option("--seed", seed, "Seed of the game's random stream (default: from the clock)");
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  if (const Status status = game.Validate(); !status.ok()) {
    std::cerr << argv[0] << ": error: " << status.message() << "\n";
    return cli::kExitUsage;
  }
  if (!isatty(STDIN_FILENO)) {
    std::cerr << argv[0]
              << ": error: standard input is not a terminal; play reads your keys from one.\n"
                 "Run it in a terminal. For the game's rules as data, see 'taxi model'.\n";
    return cli::kExitUsage;
  }
  if (seed_option->count() == 0) {
    seed = static_cast<uint64_t>(std::chrono::system_clock::now().time_since_epoch().count());
  }
  cli::PrintEffectiveOptions(app, quiet);

  Session session(game, seed, DetectColorMode(stdout));
  {
    const RawTerminal terminal;
    session.Run();
  }
  std::cout << "taxi play: " << session.games() << (session.games() == 1 ? " game" : " games");
  if (session.any_finished()) std::cout << ", best score " << RoundedNumber(session.best_score());
  std::cout << " (seed " << seed << ")\n";
  return cli::kExitOk;
}

}  // namespace taxirl::commands
