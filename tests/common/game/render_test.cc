// Snapshots of the terminal renderer, plain and coloured, and how the colour mode is chosen.
#include "common/game/render.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdio>
#include <optional>
#include <regex>
#include <string>

namespace taxirl {
namespace {

constexpr int kR = 0, kG = 1, kY = 2, kB = 3;
constexpr const char* kLegend =
    "[ ] taxi   { } taxi with passenger   * * passenger   ( ) destination\n";

std::string StripAnsi(const std::string& text) {
  return std::regex_replace(text, std::regex("\x1b\\[[0-9;]*m"), "");
}

TEST(RenderPlain, ClassicStartWithAnEmptyTaxi) {
  const int state = EncodeState({2, 1, kR, kG, 0});
  EXPECT_EQ(RenderFrame(Game::kClassic, state, FrameInfo{}, ColorMode::kPlain),
            std::string("+-------------------+\n"
                        "|*R*:   |   :   :(G)|\n"
                        "|   :   |   :   :   |\n"
                        "|   :[ ]:   :   :   |\n"
                        "|   |   :   |   :   |\n"
                        "| Y |   :   | B :   |\n"
                        "+-------------------+\n"
                        "Passenger: waiting at R   Destination: G\n"
                        "Step 0   Last action: none   Return: 0\n") +
                kLegend);
}

TEST(RenderPlain, ThreePassengersWithThePassengerAboard) {
  const int state = EncodeState({0, 4, kInTaxi, kB, 1});
  const FrameInfo info{12, kSouth, -1, -12};
  EXPECT_EQ(RenderFrame(Game::kThreePassengers, state, info, ColorMode::kPlain),
            std::string("+-------------------+\n"
                        "| R :   |   :   :{G}|\n"
                        "|   :   |   :   :   |\n"
                        "|   :   :   :   :   |\n"
                        "|   |   :   |   :   |\n"
                        "| Y |   :   |(B):   |\n"
                        "+-------------------+\n"
                        "Passenger: in the taxi   Destination: B   Delivered: 1 of 3\n"
                        "Step 12   Last action: South   Reward: -1   Return: -12\n") +
                kLegend);
}

TEST(RenderPlain, TheTaxiOnTheWaitingPassengersStandShowsTheTaxi) {
  const int state = EncodeState({4, 0, kY, kR, 0});
  const FrameInfo info{3, kWest, -1, -3};
  EXPECT_EQ(RenderFrame(Game::kClassic, state, info, ColorMode::kPlain),
            std::string("+-------------------+\n"
                        "|(R):   |   :   : G |\n"
                        "|   :   |   :   :   |\n"
                        "|   :   :   :   :   |\n"
                        "|   |   :   |   :   |\n"
                        "|[Y]|   :   | B :   |\n"
                        "+-------------------+\n"
                        "Passenger: waiting at Y   Destination: R\n"
                        "Step 3   Last action: West   Reward: -1   Return: -3\n") +
                kLegend);
}

TEST(RenderPlain, TheLastDeliveryOfThreeSaysThreeOfThree) {
  const int state = EncodeState({4, 3, kB, kB, 2});
  const FrameInfo info{40, kDropoff, 20, 23.5};
  EXPECT_EQ(RenderFrame(Game::kThreePassengers, state, info, ColorMode::kPlain),
            std::string("+-------------------+\n"
                        "| R :   |   :   : G |\n"
                        "|   :   |   :   :   |\n"
                        "|   :   :   :   :   |\n"
                        "|   |   :   |   :   |\n"
                        "| Y |   :   |[B]:   |\n"
                        "+-------------------+\n"
                        "Passenger: delivered at B   Destination: B   Delivered: 3 of 3\n"
                        "Step 40   Last action: Dropoff   Reward: 20   Return: 23.5\n") +
                kLegend);
}

TEST(RenderAnsi, PaintsTaxiPassengerAndDestination) {
  // Empty taxi on the waiting passenger's stand: bold blue on yellow.
  const int state = EncodeState({0, 0, kR, kY, 0});
  const FrameInfo info{12, kSouth, -1, -12};
  EXPECT_EQ(RenderFrame(Game::kThreePassengers, state, info, ColorMode::kAnsi),
            std::string("+-------------------+\n"
                        "|\x1b[1;34;43m[R]\x1b[0m:   |   :   : G |\n"
                        "|   :   |   :   :   |\n"
                        "|   :   :   :   :   |\n"
                        "|   |   :   |   :   |\n"
                        "|\x1b[35m(Y)\x1b[0m|   :   | B :   |\n"
                        "+-------------------+\n"
                        "Passenger: waiting at \x1b[1;34mR\x1b[0m   Destination: "
                        "\x1b[35mY\x1b[0m   Delivered: 0 of 3\n"
                        "Step 12   Last action: South   Reward: -1   Return: -12\n") +
                kLegend);
}

TEST(RenderAnsi, AFullTaxiIsGreenAndAnEmptyOneYellow) {
  const std::string full = RenderMap(EncodeState({2, 2, kInTaxi, kG, 0}), ColorMode::kAnsi);
  EXPECT_EQ(full,
            "+-------------------+\n"
            "| R :   |   :   :\x1b[35m(G)\x1b[0m|\n"
            "|   :   |   :   :   |\n"
            "|   :   :\x1b[30;42m{ }\x1b[0m:   :   |\n"
            "|   |   :   |   :   |\n"
            "| Y |   :   | B :   |\n"
            "+-------------------+\n");
  const std::string empty = RenderMap(EncodeState({2, 2, kB, kG, 0}), ColorMode::kAnsi);
  EXPECT_NE(empty.find("\x1b[30;43m[ ]\x1b[0m"), std::string::npos);
  EXPECT_NE(empty.find("\x1b[1;34m*B*\x1b[0m"), std::string::npos);
}

TEST(Render, WithoutEscapesTheColouredFrameIsThePlainOneForEveryState) {
  const FrameInfo info{7, kPickup, -10, -16};
  for (int state = 0; state < 3 * kClassicStates; ++state) {
    const std::string plain = RenderFrame(Game::kThreePassengers, state, info, ColorMode::kPlain);
    ASSERT_EQ(plain.find('\x1b'), std::string::npos) << "state " << state;
    ASSERT_EQ(StripAnsi(RenderFrame(Game::kThreePassengers, state, info, ColorMode::kAnsi)), plain)
        << "state " << state;
  }
}

TEST(Render, EveryPlainMapMarksTheTaxiOnceAndThePassengerAndDestinationWhenVisible) {
  for (int state = 0; state < kClassicStates; ++state) {
    const TaxiState s = DecodeState(state);
    const std::string map = RenderMap(state, ColorMode::kPlain);
    const bool aboard = s.passenger == kInTaxi;
    const char open = aboard ? '{' : '[';
    const size_t taxi = map.find(open);
    ASSERT_NE(taxi, std::string::npos) << state;
    ASSERT_EQ(map.find(open, taxi + 1), std::string::npos) << state;
    ASSERT_EQ(map.find(aboard ? '[' : '{'), std::string::npos) << state;
    // Row r of the grid is line 1 + r; cell c starts at column 1 + 4c.
    ASSERT_EQ(taxi, static_cast<size_t>((1 + s.row) * 22 + 1 + 4 * s.col)) << state;
    const auto cell_at = [&](int stand) {
      return static_cast<size_t>((1 + kStands[stand].row) * 22 + 1 + 4 * kStands[stand].col);
    };
    const bool passenger_visible = !aboard && cell_at(s.passenger) != taxi;
    if (passenger_visible) {
      ASSERT_EQ(map.substr(cell_at(s.passenger), 3),
                std::string("*") + kStandLetters[s.passenger] + "*")
          << state;
    }
    const bool destination_visible =
        cell_at(s.destination) != taxi && (aboard || s.passenger != s.destination);
    if (destination_visible) {
      ASSERT_EQ(map.substr(cell_at(s.destination), 3),
                std::string("(") + kStandLetters[s.destination] + ")")
          << state;
    }
  }
}

// Sets or clears an environment variable for one scope.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    if (value != nullptr) {
      setenv(name, value, 1);
    } else {
      unsetenv(name);
    }
  }
  ~ScopedEnv() {
    if (old_) {
      setenv(name_, old_->c_str(), 1);
    } else {
      unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// The two ends of a fresh pseudo-terminal; the secondary end is a terminal to isatty().
struct PseudoTerminal {
  PseudoTerminal() {
    primary = posix_openpt(O_RDWR | O_NOCTTY);
    if (primary < 0 || grantpt(primary) != 0 || unlockpt(primary) != 0) return;
    const char* name = ptsname(primary);
    if (name != nullptr) secondary = std::fopen(name, "w");
  }
  ~PseudoTerminal() {
    if (secondary != nullptr) std::fclose(secondary);
    if (primary >= 0) close(primary);
  }
  int primary = -1;
  FILE* secondary = nullptr;
};

TEST(DetectColorMode, ATerminalGetsColourUnlessNoColorOrDumb) {
  PseudoTerminal terminal;
  ASSERT_NE(terminal.secondary, nullptr) << "could not open a pseudo-terminal";
  {
    ScopedEnv no_color("NO_COLOR", nullptr);
    ScopedEnv term("TERM", "xterm-256color");
    EXPECT_EQ(DetectColorMode(terminal.secondary), ColorMode::kAnsi);
  }
  {
    ScopedEnv no_color("NO_COLOR", "1");
    ScopedEnv term("TERM", "xterm-256color");
    EXPECT_EQ(DetectColorMode(terminal.secondary), ColorMode::kPlain);
  }
  {
    ScopedEnv no_color("NO_COLOR", "");  // an empty NO_COLOR does not count
    ScopedEnv term("TERM", "xterm-256color");
    EXPECT_EQ(DetectColorMode(terminal.secondary), ColorMode::kAnsi);
  }
  {
    ScopedEnv no_color("NO_COLOR", nullptr);
    ScopedEnv term("TERM", "dumb");
    EXPECT_EQ(DetectColorMode(terminal.secondary), ColorMode::kPlain);
  }
}

TEST(DetectColorMode, APipeIsPlain) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  FILE* writer = fdopen(fds[1], "w");
  ASSERT_NE(writer, nullptr);
  ScopedEnv no_color("NO_COLOR", nullptr);
  ScopedEnv term("TERM", "xterm-256color");
  EXPECT_EQ(DetectColorMode(writer), ColorMode::kPlain);
  std::fclose(writer);
  close(fds[0]);
}

}  // namespace
}  // namespace taxirl
