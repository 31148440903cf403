#include "common/base/status.h"

#include <cstdio>
#include <cstdlib>

namespace taxirl {

std::string Status::ToString() const {
  switch (code_) {
    case Code::kOk:
      return "OK";
    case Code::kInvalidArgument:
      return "invalid argument: " + message_;
    case Code::kCorruption:
      return "corruption: " + message_;
    case Code::kIoError:
      return "I/O error: " + message_;
    case Code::kUnavailable:
      return "unavailable: " + message_;
    case Code::kFailedPrecondition:
      return "failed precondition: " + message_;
  }
  return message_;
}

namespace status_internal {

void AbortResult(const char* what, const Status& status) {
  std::fprintf(stderr, "Result: %s: %s\n", what, status.ToString().c_str());
  std::abort();
}

}  // namespace status_internal

}  // namespace taxirl
