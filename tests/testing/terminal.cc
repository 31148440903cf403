#include "tests/testing/terminal.h"

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <unistd.h>

namespace taxirl::testutil {

PseudoTerminal::PseudoTerminal(std::optional<winsize> size) {
  primary_ = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (primary_ < 0 || grantpt(primary_) != 0 || unlockpt(primary_) != 0) return;
  if (size && ioctl(primary_, TIOCSWINSZ, &*size) != 0) return;
  const char* name = ptsname(primary_);
  if (name != nullptr) secondary_ = name;
}

PseudoTerminal::~PseudoTerminal() {
  if (primary_ >= 0) close(primary_);
}

int PseudoTerminal::Read(int timeout_ms, std::string* screen) {
  pollfd fd = {primary_, POLLIN, 0};
  if (poll(&fd, 1, timeout_ms) <= 0) return 0;
  char buffer[4096];
  const ssize_t n = read(primary_, buffer, sizeof(buffer));
  if (n <= 0) return -1;
  screen->append(buffer, static_cast<size_t>(n));
  return static_cast<int>(n);
}

bool PseudoTerminal::Type(const std::string& keys) {
  return write(primary_, keys.data(), keys.size()) == static_cast<ssize_t>(keys.size());
}

bool PseudoTerminal::Resize(unsigned short rows, unsigned short columns) {
  const winsize size{rows, columns, 0, 0};
  return ioctl(primary_, TIOCSWINSZ, &size) == 0;
}

termios PseudoTerminal::Settings() const {
  termios settings{};
  tcgetattr(primary_, &settings);
  return settings;
}

}  // namespace taxirl::testutil
