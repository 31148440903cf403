// The keys of `taxi play`: bytes from the terminal turned into what the player asked for.
#pragma once

namespace taxirl::commands {

enum class PlayCommand { kNone, kMove, kPickup, kDropoff, kNewGame, kQuit };

struct PlayKey {
  PlayCommand command = PlayCommand::kNone;
  int action = -1;  // for kMove, kPickup and kDropoff
};

// The keys, as the help line shows them.
inline constexpr char kPlayKeysLine[] =
    "Move: arrows or w a s d   Pickup: p   Dropoff: D (shift-d) or o   New game: r   Quit: q";
// The same for a narrow terminal.
inline constexpr char kPlayKeysShortLine[] = "wasd/arrows move  p pickup  D dropoff  r new  q quit";

// Turns bytes into keys, one byte at a time. Arrow keys come as ESC [ A..D (or ESC O A..D)
// and may be split across reads, so the decoder keeps its place between bytes. Ctrl-C as a
// byte (raw mode) is Quit.
class PlayKeyDecoder {
 public:
  PlayKey Feed(unsigned char byte);

 private:
  int escape_ = 0;  // 0 none, 1 after ESC, 2 after ESC [
};

}  // namespace taxirl::commands
