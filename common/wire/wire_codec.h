// The wire codec: the one place that turns proto/taxirl.proto messages into taxirl types
// and Eigen blocks and back.
//
// Everything that comes off the wire is checked here before anyone uses it: a frame must
// parse, carry our protocol version and a body; a game and a shape must be valid and
// consistent; a block must have exactly the size of the shape, finite values and, when
// sparse, ascending in-range rows. A failed check returns a Status that says what was
// wanted and what came; nothing here aborts on bad input.
//
// Thread safety: free functions without shared state.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "common/base/status.h"
#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"
#include "common/training/train_options.h"
#include "common/wire/shared_proto.h"
#include "proto/taxirl.pb.h"

namespace taxirl {

// Envelope.protocol_version of this build. A frame of another version is refused
// (DecodeEnvelope), so bump it on any change of the messages that a peer built from an
// older proto/taxirl.proto would misread.
inline constexpr uint32_t kProtocolVersion = 4;

// Stamps kProtocolVersion into *envelope and serializes it into *frame (reusing its
// capacity).
void EncodeEnvelope(wire::Envelope* envelope, std::string* frame);
std::string EncodeEnvelope(wire::Envelope* envelope);

// Parses one frame into *envelope (cleared first, its capacity reused). Fails with
//   kCorruption          empty frame, bytes that do not parse, or no message in the body;
//   kFailedPrecondition  a well-formed envelope of another protocol version: answer with
//                        Error{ERROR_PROTOCOL_VERSION}.
Status DecodeEnvelope(std::string_view frame, wire::Envelope* envelope);

// An Error envelope, ready to send.
std::string EncodeError(wire::Error::Code code, const std::string& message);

// The game and the network shape travel as proto/shared.proto's messages:
// common/wire/shared_proto.h converts them.

// The learning-rule fields of TrainOptions. FromWire overwrites exactly those fields of
// *options (the game, network and stop criteria come from elsewhere) and validates them.
void TrainOptionsToWire(const TrainOptions& options, wire::TrainOptions* out);
Status TrainOptionsFromWire(const wire::TrainOptions& in, TrainOptions* options);

// Weights: a dense block of exactly `num_parameters` finite floats.
void EncodeWeights(const Eigen::VectorXf& weights, uint64_t version, wire::WeightsReply* out);
Status DecodeWeights(const wire::WeightsReply& in, int64_t num_parameters,
                     Eigen::VectorXf* weights);
// A whole WeightsReply envelope, ready to send to any number of peers (SendShared): the
// learner encodes it once per version.
std::shared_ptr<const std::string> EncodeWeightsFrame(const Eigen::VectorXf& weights,
                                                      uint64_t version);

// Gradients. kSparseWhenSmaller sends the first layer's weight matrix as the columns a
// rollout touched (one per active input unit: the states visited, for one-hot input)
// when that is smaller than the dense block; the learner reassembles the dense vector.
enum class GradientEncoding { kDense, kSparseWhenSmaller };
void EncodeGradient(const NetworkShape& shape, const Eigen::VectorXf& gradient,
                    GradientEncoding encoding, wire::GradientPush* out);
// Writes the dense gradient into *gradient (resized to the shape's num_parameters).
Status DecodeGradient(const NetworkShape& shape, const wire::GradientPush& in,
                      Eigen::VectorXf* gradient);

// Rollout counters, checked: non-negative counts, a finite sum.
Status CheckCounters(const wire::RolloutCounters& counters);

}  // namespace taxirl
