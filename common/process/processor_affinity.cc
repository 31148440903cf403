#include "common/process/processor_affinity.h"

#include <sched.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace taxirl {
namespace {

bool AllowedProcessors(cpu_set_t* set) {
  CPU_ZERO(set);
  return sched_getaffinity(0, sizeof(*set), set) == 0;
}

}  // namespace

int AllowedProcessorCount() {
  cpu_set_t set;
  if (!AllowedProcessors(&set)) return 1;
  const int count = CPU_COUNT(&set);
  return count > 0 ? count : 1;
}

Status PinToProcessor(int index) {
  cpu_set_t allowed;
  if (!AllowedProcessors(&allowed)) {
    return Status::IoError("sched_getaffinity: " + std::string(std::strerror(errno)));
  }
  const int count = CPU_COUNT(&allowed);
  if (index < 0 || index >= count) {
    return Status::InvalidArgument("cpu: required 0-" + std::to_string(count - 1) +
                                   " (this process may use " + std::to_string(count) +
                                   " processors), got " + std::to_string(index));
  }
  int seen = 0;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (!CPU_ISSET(cpu, &allowed)) continue;
    if (seen++ != index) continue;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpu, &one);
    if (sched_setaffinity(0, sizeof(one), &one) != 0) {
      return Status::IoError("sched_setaffinity: " + std::string(std::strerror(errno)));
    }
    return Status::Ok();
  }
  return Status::FailedPrecondition("processor " + std::to_string(index) + " not in the mask");
}

}  // namespace taxirl
