#include "learner/tabular/sampled_evaluation.h"

#include <cmath>
#include <string>

#include "learner/tabular/option_checks.h"

namespace taxirl {

int BeginEvaluationEpisode(std::span<const int> start_states, TaxiWorld* world, Rng* draws) {
  int state = world->Reset().state;
  if (!start_states.empty()) {
    state = start_states[draws->UniformInt(static_cast<uint32_t>(start_states.size()))];
    world->SetState(state);
  }
  return state;
}

Status DirectEvaluationOptions::Validate() const {
  if (Status s = CheckGamma(gamma); !s.ok()) return s;
  if (Status s = CheckAtLeast("episodes", episodes, 1); !s.ok()) return s;
  return Status::Ok();
}

Status TdEvaluationOptions::Validate() const {
  if (Status s = CheckGamma(gamma); !s.ok()) return s;
  if (Status s = CheckStepSize("alpha", alpha); !s.ok()) return s;
  if (Status s = CheckAtLeast("max steps", max_steps, 1); !s.ok()) return s;
  return Status::Ok();
}

EvaluationError ErrorAgainst(const SampledEvaluationResult& estimate,
                             std::span<const double> exact_values) {
  EvaluationError error;
  double sum = 0.0;
  for (size_t s = 0; s < estimate.values.size(); ++s) {
    if (estimate.visits[s] == 0) continue;
    const double e = std::abs(estimate.values[s] - exact_values[s]);
    error.max_abs = std::max(error.max_abs, e);
    sum += e;
    ++error.visited_states;
  }
  if (error.visited_states > 0) error.mean_abs = sum / error.visited_states;
  return error;
}

}  // namespace taxirl
