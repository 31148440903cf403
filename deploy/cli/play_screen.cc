#include "deploy/cli/play_screen.h"

#include <poll.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <string_view>

#include "deploy/cli/play_keys.h"

namespace taxirl::commands {
namespace {

// The lines a frame takes: title, score, the map and status lines, help, event, message.
constexpr unsigned kScreenLines = 16;

volatile sig_atomic_t resized = 0;
void OnResize(int) { resized = 1; }

struct sigaction old_resize_action {};

}  // namespace

std::optional<ScreenSize> TerminalSize() {
  winsize size{};
  if (ioctl(STDOUT_FILENO, TIOCGWINSZ, &size) != 0 || size.ws_row == 0) return std::nullopt;
  return ScreenSize{size.ws_row, size.ws_col};
}

ScreenSize PlayMinimumSize() {
  return {kScreenLines, static_cast<unsigned>(std::string_view(kPlayKeysShortLine).size())};
}

std::string TooSmallMessage(const ScreenSize& size) {
  const ScreenSize needed = PlayMinimumSize();
  if (size.rows >= needed.rows && size.columns >= needed.columns) return "";
  return "The terminal is " + std::to_string(size.columns) + "x" + std::to_string(size.rows) +
         "; taxi play needs " + std::to_string(needed.columns) + "x" + std::to_string(needed.rows) +
         ".\nEnlarge it, or q to quit.\n";
}

void WriteScreen(const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(STDOUT_FILENO, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    done += static_cast<size_t>(n);
  }
}

ResizeWatch::ResizeWatch() {
  struct sigaction action {};
  action.sa_handler = OnResize;
  sigemptyset(&action.sa_mask);
  sigaction(SIGWINCH, &action, &old_resize_action);
  sigset_t resize;
  sigemptyset(&resize);
  sigaddset(&resize, SIGWINCH);
  sigprocmask(SIG_BLOCK, &resize, &old_mask_);
}

ResizeWatch::~ResizeWatch() {
  sigprocmask(SIG_SETMASK, &old_mask_, nullptr);
  sigaction(SIGWINCH, &old_resize_action, nullptr);
}

ResizeWatch::Event ResizeWatch::WaitForKeys() const {
  // ppoll unblocks SIGWINCH only while it waits, atomically: a resize pending since the
  // last wait interrupts it at once.
  sigset_t waiting = old_mask_;
  sigdelset(&waiting, SIGWINCH);
  while (true) {
    pollfd input = {STDIN_FILENO, POLLIN, 0};
    const int ready = ppoll(&input, 1, nullptr, &waiting);
    if (ready < 0 && errno == EINTR) {
      if (resized) {
        resized = 0;
        return Event::kResized;
      }
      continue;
    }
    if (ready < 0) return Event::kClosed;
    if (input.revents & POLLIN) return Event::kKeys;
    return Event::kClosed;  // POLLHUP or POLLERR without data
  }
}

}  // namespace taxirl::commands
