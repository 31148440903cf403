#include "learner/tabular/option_checks.h"

#include <string>

#include "common/base/format.h"

namespace taxirl {
Status CheckGamma(double gamma) {
  if (gamma > 0.0 && gamma <= 1.0) return Status::Ok();
  return Status::InvalidArgument("gamma: required a number in (0, 1], got " + ShortNumber(gamma));
}

Status CheckTolerance(double tolerance) {
  if (tolerance >= 0.0) return Status::Ok();
  return Status::InvalidArgument("tolerance: required a number >= 0, got " +
                                 ShortNumber(tolerance));
}

Status CheckAtLeast(std::string_view name, int64_t value, int64_t minimum) {
  if (value >= minimum) return Status::Ok();
  return Status::InvalidArgument(std::string(name) + ": required at least " +
                                 std::to_string(minimum) + ", got " + std::to_string(value));
}

Status CheckStepSize(std::string_view name, const Schedule& schedule) {
  if (Status status = schedule.Validate(std::string(name), 0.0, 1.0); !status.ok()) {
    return status;
  }
  if (schedule.initial == 0.0) {
    return Status::InvalidArgument(std::string(name) + ": required a number in (0, 1], got 0");
  }
  return Status::Ok();
}

}  // namespace taxirl
