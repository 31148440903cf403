#include "deploy/cli/play_keys.h"

#include "common/game/taxi_world.h"

namespace taxirl::commands {

PlayKey PlayKeyDecoder::Feed(unsigned char byte) {
  if (escape_ == 1) {
    escape_ = (byte == '[' || byte == 'O') ? 2 : 0;
    return {};
  }
  if (escape_ == 2) {
    escape_ = 0;
    switch (byte) {
      case 'A':
        return {PlayCommand::kMove, kNorth};
      case 'B':
        return {PlayCommand::kMove, kSouth};
      case 'C':
        return {PlayCommand::kMove, kEast};
      case 'D':
        return {PlayCommand::kMove, kWest};
      default:
        return {};
    }
  }
  switch (byte) {
    case 0x1b:
      escape_ = 1;
      return {};
    case 'w':
    case 'W':
      return {PlayCommand::kMove, kNorth};
    case 's':
    case 'S':
      return {PlayCommand::kMove, kSouth};
    case 'a':
    case 'A':
      return {PlayCommand::kMove, kWest};
    case 'd':
      return {PlayCommand::kMove, kEast};
    case 'p':
    case 'P':
      return {PlayCommand::kPickup, kPickup};
    case 'D':
    case 'o':
    case 'O':
      return {PlayCommand::kDropoff, kDropoff};
    case 'r':
    case 'R':
      return {PlayCommand::kNewGame, -1};
    case 'q':
    case 'Q':
    case 0x03:
      return {PlayCommand::kQuit, -1};
    default:
      return {};
  }
}

}  // namespace taxirl::commands
