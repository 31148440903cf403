// Paranoid Pirate liveness defaults, shared by the learner and the workers: how often each
// side must be heard from, and how many missed intervals mean "gone". The learner's values
// (its options) travel to the workers in the RegisterReply; a worker uses these until then.
#pragma once

#include <chrono>

namespace taxirl {

inline constexpr std::chrono::milliseconds kDefaultHeartbeatInterval{250};
inline constexpr int kDefaultHeartbeatLiveness = 4;

}  // namespace taxirl
