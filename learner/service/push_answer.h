// PushAnswer: a gradient push the learner has handled and will answer with an Ack once the
// batch it came in is done (a2c: once its step is applied). Plain value.
#pragma once

#include <cstdint>
#include <string>

#include "proto/taxirl.pb.h"

namespace taxirl {

struct PushAnswer {
  std::string worker_id = {};
  wire::Ack::Verdict verdict = wire::Ack::VERDICT_APPLIED;
  std::string reason = {};
  bool want_weights = false;
  int64_t held_version = 0;    // the version of the weights the worker holds
  double gradient_norm = 0.0;  // a2c: fed to the admission window once the step is applied
  int64_t env_steps = 0;       // a2c: added to the worker's once the step is applied
};

}  // namespace taxirl
