#include "common/game/render.h"

#include <unistd.h>

#include <cstdlib>
#include <cstring>

#include "common/base/format.h"

namespace taxirl {
namespace {

constexpr const char* kReset = "\x1b[0m";
// SGR parameters, as Gymnasium's ansi render colours them.
constexpr const char* kTaxiEmpty = "43";    // yellow background
constexpr const char* kTaxiFull = "42";     // green background
constexpr const char* kTaxiText = "30";     // black text on the taxi
constexpr const char* kPassenger = "1;34";  // bold blue
constexpr const char* kDestination = "35";  // magenta

// `text` painted with SGR `params` in ANSI mode, as is in plain mode.
void AppendPainted(std::string* out, std::string_view text, const std::string& params,
                   ColorMode mode) {
  if (mode == ColorMode::kAnsi && !params.empty()) {
    *out += "\x1b[";
    *out += params;
    *out += 'm';
    *out += text;
    *out += kReset;
  } else {
    *out += text;
  }
}

std::string StandName(int stand) { return std::string(1, kStandLetters[stand]); }

}  // namespace

ColorMode DetectColorMode(FILE* stream) {
  const char* no_color = std::getenv("NO_COLOR");
  if (no_color != nullptr && no_color[0] != '\0') return ColorMode::kPlain;
  const char* term = std::getenv("TERM");
  if (term != nullptr && std::strcmp(term, "dumb") == 0) return ColorMode::kPlain;
  return isatty(fileno(stream)) ? ColorMode::kAnsi : ColorMode::kPlain;
}

std::string RenderMap(int state, ColorMode mode) {
  const TaxiState s = DecodeState(state);
  const bool aboard = s.passenger == kInTaxi;
  const int width = 1 + kGridSize * 4;
  std::string out;
  out.reserve(512);
  const std::string border = "+" + std::string(width - 2, '-') + "+\n";
  out += border;
  for (int row = 0; row < kGridSize; ++row) {
    const std::string_view line = kMap[1 + row];
    out += '|';
    for (int col = 0; col < kGridSize; ++col) {
      const bool taxi = row == s.row && col == s.col;
      const bool passenger =
          !aboard && kStands[s.passenger].row == row && kStands[s.passenger].col == col;
      const bool destination =
          kStands[s.destination].row == row && kStands[s.destination].col == col;
      char cell[3] = {' ', line[2 * col + 1], ' '};
      std::string params;
      if (destination) {
        cell[0] = '(';
        cell[2] = ')';
        params = kDestination;
      }
      if (passenger) {
        cell[0] = cell[2] = '*';
        params = kPassenger;
      }
      if (taxi) {
        cell[0] = aboard ? '{' : '[';
        cell[2] = aboard ? '}' : ']';
        params = (params.empty() ? std::string(kTaxiText) : params) + ";" +
                 (aboard ? kTaxiFull : kTaxiEmpty);
      }
      AppendPainted(&out, std::string_view(cell, 3), params, mode);
      out += line[2 * col + 2];
    }
    out += '\n';
  }
  out += border;
  return out;
}

std::string RenderFrame(Game game, int state, const FrameInfo& info, ColorMode mode) {
  const TaxiState s = DecodeState(state);
  std::string out = RenderMap(state, mode);

  out += "Passenger: ";
  if (s.passenger == kInTaxi) {
    AppendPainted(&out, "in the taxi", kPassenger, mode);
  } else {
    out += s.passenger == s.destination ? "delivered at " : "waiting at ";
    AppendPainted(&out, StandName(s.passenger), kPassenger, mode);
  }
  out += "   Destination: ";
  AppendPainted(&out, StandName(s.destination), kDestination, mode);
  if (game == Game::kThreePassengers) {
    // After the last delivery the state still says delivered = 2: the third is in.
    const bool finished =
        s.passenger == s.destination && s.delivered == kThreePassengerDeliveries - 1;
    out += "   Delivered: " + std::to_string(s.delivered + (finished ? 1 : 0)) + " of " +
           std::to_string(kThreePassengerDeliveries);
  }
  out += '\n';

  out += "Step " + std::to_string(info.steps) + "   Last action: ";
  if (info.last_action < 0) {
    out += "none";
  } else {
    out +=
        std::string(ActionName(info.last_action)) + "   Reward: " + RoundedNumber(info.last_reward);
  }
  out += "   Return: " + RoundedNumber(info.total_return) + '\n';
  out += "[ ] taxi   { } taxi with passenger   * * passenger   ( ) destination\n";
  return out;
}

}  // namespace taxirl
