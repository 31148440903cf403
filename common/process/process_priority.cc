#include "common/process/process_priority.h"

#include <sys/resource.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace taxirl {

Status LowerPriority(int steps) {
  if (steps < 0 || steps > 19) {
    return Status::InvalidArgument("nice: required 0-19, got " + std::to_string(steps));
  }
  if (steps == 0) return Status::Ok();
  // On Linux, PRIO_PROCESS with 0 is the calling thread; the threads it starts inherit it.
  errno = 0;
  const int now = getpriority(PRIO_PROCESS, 0);
  if (now == -1 && errno != 0) {
    return Status::IoError("getpriority: " + std::string(std::strerror(errno)));
  }
  const int wanted = now + steps > 19 ? 19 : now + steps;
  if (setpriority(PRIO_PROCESS, 0, wanted) != 0) {
    return Status::IoError("setpriority: " + std::string(std::strerror(errno)));
  }
  return Status::Ok();
}

}  // namespace taxirl
