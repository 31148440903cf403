// The checks the solvers' option structs share, each with the message of one shape:
// "NAME: required X, got Y".
#pragma once

#include <cstdint>
#include <string_view>

#include "common/base/status.h"
#include "learner/tabular/schedule.h"

namespace taxirl {

// gamma in (0, 1].
Status CheckGamma(double gamma);
// A convergence tolerance >= 0.
Status CheckTolerance(double tolerance);
// A count (`name`: "max iterations") of at least `minimum`.
Status CheckAtLeast(std::string_view name, int64_t value, int64_t minimum);
// A step-size schedule in (0, 1]: values in [0, 1] and a first value above 0.
Status CheckStepSize(std::string_view name, const Schedule& schedule);

}  // namespace taxirl
