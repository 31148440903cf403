// The terminal side of `taxi play`: its size, whether a frame fits, writing a whole screen,
// and the window-resize signal that asks for a redraw. The raw mode itself is RawTerminal
// (raw_terminal.h).
#pragma once

#include <signal.h>

#include <optional>
#include <string>

namespace taxirl::commands {

struct ScreenSize {
  unsigned rows = 0;
  unsigned columns = 0;
};

// The size of the terminal on stdout; nullopt when it is not a terminal or does not say.
std::optional<ScreenSize> TerminalSize();

// The smallest terminal a frame of `taxi play` fits in: its lines and the short keys line.
ScreenSize PlayMinimumSize();

// "The terminal is 40x10; taxi play needs 52x16.\nEnlarge it, or q to quit.\n" when `size`
// is smaller than PlayMinimumSize(); "" when the frame fits.
std::string TooSmallMessage(const ScreenSize& size);

// Writes all of `text` to stdout with write(2) (retrying on EINTR); stops on an error.
void WriteScreen(const std::string& text);

// While it lives, a resize of the terminal (SIGWINCH) is seen by WaitForKeys; then the old
// handler and signal mask are back. SIGWINCH stays blocked except inside WaitForKeys, so a
// resize that comes while the screen is drawn is not lost. One at a time per process.
class ResizeWatch {
 public:
  ResizeWatch();
  ~ResizeWatch();
  ResizeWatch(const ResizeWatch&) = delete;
  ResizeWatch& operator=(const ResizeWatch&) = delete;

  enum class Event { kKeys, kResized, kClosed };
  // Waits until stdin has bytes (kKeys), the terminal was resized (kResized) or stdin is
  // closed or failed (kClosed).
  Event WaitForKeys() const;

 private:
  sigset_t old_mask_;
};

}  // namespace taxirl::commands
