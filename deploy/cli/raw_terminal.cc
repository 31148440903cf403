#include "deploy/cli/raw_terminal.h"

#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cstring>

namespace taxirl::commands {
namespace {

constexpr const char* kEnterScreen = "\x1b[?1049h\x1b[?25l";  // alternate screen, no cursor
constexpr const char* kLeaveScreen = "\x1b[?25h\x1b[?1049l";
constexpr int kEndSignals[] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT};

// The terminal as it was, for the signal handler: only async-signal-safe calls use it.
struct termios g_saved_termios;
volatile sig_atomic_t g_terminal_changed = 0;

void RestoreTerminal() {
  if (!g_terminal_changed) return;
  tcsetattr(STDIN_FILENO, TCSAFLUSH, &g_saved_termios);
  const ssize_t ignored = write(STDOUT_FILENO, kLeaveScreen, std::strlen(kLeaveScreen));
  (void)ignored;
  g_terminal_changed = 0;
}

void OnEndSignal(int signal_number) {
  RestoreTerminal();
  // Die of the same signal, so the parent sees why.
  ::signal(signal_number, SIG_DFL);
  ::raise(signal_number);
}

int SignalIndex(int signal_number) {
  for (int i = 0; i < 4; ++i) {
    if (kEndSignals[i] == signal_number) return i;
  }
  return 0;
}

}  // namespace

RawTerminal::RawTerminal() {
  tcgetattr(STDIN_FILENO, &g_saved_termios);
  for (int signal_number : kEndSignals) {
    struct sigaction action {};
    action.sa_handler = OnEndSignal;
    sigemptyset(&action.sa_mask);
    sigaction(signal_number, &action, &old_actions_[SignalIndex(signal_number)]);
  }
  struct termios raw = g_saved_termios;
  raw.c_lflag &= ~(ICANON | ECHO);
  raw.c_iflag &= ~(IXON | ICRNL);
  raw.c_cc[VMIN] = 1;
  raw.c_cc[VTIME] = 0;
  // Ctrl-Z would stop the program with the terminal still raw; Ctrl-C still quits.
  raw.c_cc[VSUSP] = _POSIX_VDISABLE;
  g_terminal_changed = 1;
  tcsetattr(STDIN_FILENO, TCSAFLUSH, &raw);
  const ssize_t ignored = write(STDOUT_FILENO, kEnterScreen, std::strlen(kEnterScreen));
  (void)ignored;
}

RawTerminal::~RawTerminal() {
  RestoreTerminal();
  for (int signal_number : kEndSignals) {
    sigaction(signal_number, &old_actions_[SignalIndex(signal_number)], nullptr);
  }
}

std::optional<char> ReadKey(std::chrono::milliseconds timeout) {
  pollfd input{STDIN_FILENO, POLLIN, 0};
  const int ready = ::poll(&input, 1, timeout.count() < 0 ? -1 : static_cast<int>(timeout.count()));
  if (ready <= 0) return std::nullopt;
  char key = 0;
  if (::read(STDIN_FILENO, &key, 1) != 1) return std::nullopt;
  return key;
}

}  // namespace taxirl::commands
