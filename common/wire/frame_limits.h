// How large a frame the learner accepts, derived from the run's network.
//
// The largest message a legitimate peer sends is a dense GradientPush of the run's network:
// the sparse encoding is used only when it is smaller, and the counters are a fixed handful
// of numbers, so neither rollouts_per_push nor the rollout's length changes the bound. The
// bound is the encoded size of such a message (built and measured through the wire codec,
// not estimated), and the learner refuses frames a few times larger than it before they are
// read into memory (ZmqServerOptions::max_message_bytes). A network whose push cannot fit
// in kMaxFrameBytes is refused at start: its every gradient would be dropped.
//
// Thread safety: free functions without shared state.
#pragma once

#include <cstdint>

#include "common/base/status.h"
#include "common/net/actor_critic_net.h"

namespace taxirl {

// No frame is ever larger: what one received frame may cost the learner in memory.
inline constexpr int64_t kMaxFrameBytes = int64_t{64} << 20;
// The limit is this multiple of the largest legitimate message: room for a longer worker
// id or a future field, while a hostile frame costs at most a few real ones.
inline constexpr int64_t kFrameLimitFactor = 4;
// Floor of the limit: a tiny network's push is a few hundred bytes, but a Register with a
// long worker id, a StatsRequest or an Error must always pass.
inline constexpr int64_t kMinFrameLimitBytes = int64_t{64} << 10;
// The longest worker id the bound is computed with (host name, pid and a counter fit).
inline constexpr int kLongestWorkerIdBytes = 256;

// The encoded size of the largest legitimate GradientPush envelope for `shape` (valid):
// dense, every counter and version at its widest varint, a worker id of
// kLongestWorkerIdBytes.
int64_t LargestPushBytes(const NetworkShape& shape);

// The learner's frame limit for `shape`: kFrameLimitFactor x LargestPushBytes, within
// [kMinFrameLimitBytes, kMaxFrameBytes]. Fails with InvalidArgument "network too large for
// one message: N bytes; required <= M; use a smaller --hidden" when the push alone exceeds
// kMaxFrameBytes.
Result<int64_t> FrameLimitBytes(const NetworkShape& shape);

}  // namespace taxirl
