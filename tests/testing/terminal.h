// A pseudo-terminal for a program under test: the program runs on its secondary side
// (BackgroundProcess with ChildStdio::Terminal(secondary()), tests/testing/process.h), the
// test types into the primary side and reads what the program drew. Not thread-safe.
#pragma once

#include <sys/ioctl.h>
#include <termios.h>

#include <optional>
#include <string>

namespace taxirl::testutil {

class PseudoTerminal {
 public:
  // A new terminal, of window size `size` when given.
  explicit PseudoTerminal(std::optional<winsize> size = std::nullopt);
  ~PseudoTerminal();
  PseudoTerminal(const PseudoTerminal&) = delete;
  PseudoTerminal& operator=(const PseudoTerminal&) = delete;

  // False when the terminal could not be made; nothing else works then.
  bool opened() const { return !secondary_.empty(); }
  // The path of the secondary side, for the program.
  const std::string& secondary() const { return secondary_; }

  // Appends to *screen what the program wrote within `timeout_ms`: the bytes read, 0 when
  // nothing came in time, -1 once the terminal is closed (EOF, or EIO after the program
  // exited).
  int Read(int timeout_ms, std::string* screen);
  // Types `keys`; true when all were written.
  bool Type(const std::string& keys);
  // A new window size; the kernel sends the program SIGWINCH, as a terminal emulator does.
  bool Resize(unsigned short rows, unsigned short columns);
  // The terminal settings as the program left them.
  termios Settings() const;

 private:
  int primary_ = -1;
  std::string secondary_;
};

}  // namespace taxirl::testutil
