#include "common/wire/frame_limits.h"

#include <Eigen/Core>
#include <algorithm>
#include <limits>
#include <string>

#include "common/wire/wire_codec.h"
#include "proto/taxirl.pb.h"

namespace taxirl {

int64_t LargestPushBytes(const NetworkShape& shape) {
  wire::Envelope envelope;
  wire::GradientPush* push = envelope.mutable_gradient_push();
  push->set_worker_id(std::string(kLongestWorkerIdBytes, 'w'));
  push->set_version(std::numeric_limits<uint64_t>::max());
  push->set_held_version(std::numeric_limits<uint64_t>::max());
  push->set_want_weights(true);
  // Packed floats cost 4 bytes each whatever their value: zeros measure any gradient.
  EncodeGradient(shape, Eigen::VectorXf::Zero(shape.num_parameters()), GradientEncoding::kDense,
                 push);
  push->mutable_counters()->set_env_steps(std::numeric_limits<int64_t>::max());
  push->mutable_counters()->set_episodes(std::numeric_limits<int64_t>::max());
  push->mutable_counters()->set_sum_of_returns(-1.0);
  // The varint sizes of the envelope's own fields are part of it: measure the real thing
  // (the size protobuf would serialize, without building the bytes of a large network).
  envelope.set_protocol_version(kProtocolVersion);
  return static_cast<int64_t>(envelope.ByteSizeLong());
}

Result<int64_t> FrameLimitBytes(const NetworkShape& shape) {
  const int64_t largest = LargestPushBytes(shape);
  if (largest > kMaxFrameBytes) {
    return Status::InvalidArgument("network too large for one message: " + std::to_string(largest) +
                                   " bytes (" + shape.Describe() + "); required <= " +
                                   std::to_string(kMaxFrameBytes) + "; use a smaller --hidden");
  }
  return std::clamp(kFrameLimitFactor * largest, kMinFrameLimitBytes, kMaxFrameBytes);
}

}  // namespace taxirl
