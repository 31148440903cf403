// Schedule: a hyper-parameter (a step size alpha, an exploration rate epsilon) that moves
// from `initial` to `final` over the first `horizon` fraction of a run's budget, and then
// stays at `final`.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>

#include "common/base/format.h"
#include "common/base/status.h"

namespace taxirl {

struct Schedule {
  enum class Kind {
    kConstant,     // always `initial`
    kLinear,       // a straight line from `initial` to `final`
    kExponential,  // a geometric one (both must be > 0)
  };
  Kind kind = Kind::kConstant;
  double initial = 0.1;
  double final = 0.1;
  double horizon = 1.0;  // in (0, 1]: the fraction of the budget the change takes

  // The value after `progress` (in [0, 1]) of the budget.
  double At(double progress) const {
    if (kind == Kind::kConstant) return initial;
    const double t = std::min(1.0, progress / horizon);
    if (kind == Kind::kLinear) return initial + (final - initial) * t;
    return initial * std::pow(final / initial, t);
  }

  // `name` ("alpha") names the option in the message; values must lie in [low, high].
  Status Validate(const std::string& name, double low, double high) const {
    for (double value : {initial, final}) {
      if (!(value >= low && value <= high)) {
        return Status::InvalidArgument(name + ": required a number in [" + ShortNumber(low) + ", " +
                                       ShortNumber(high) + "], got " + ShortNumber(value));
      }
    }
    if (kind == Kind::kExponential && !(initial > 0.0 && final > 0.0)) {
      return Status::InvalidArgument(name + ": an exponential schedule required values > 0, got " +
                                     ShortNumber(initial) + " and " + ShortNumber(final));
    }
    if (!(horizon > 0.0 && horizon <= 1.0)) {
      return Status::InvalidArgument(name + " horizon: required a fraction in (0, 1], got " +
                                     ShortNumber(horizon));
    }
    return Status::Ok();
  }
};

}  // namespace taxirl
