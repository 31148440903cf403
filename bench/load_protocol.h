// What the learner-capacity load generator (bench/learner_load.cc) says and hears: the one
// place in bench/ that knows proto/taxirl.proto's messages, so that a change of the protocol
// is adapted here and nowhere else.
//
// The pushes are real: RecordRealPushes() runs the worker's own learning rule
// (worker/rules/actor_critic.h) on the given options, as a fresh worker would from the initial
// weights, and encodes each rollout exactly as taxi-worker does (common/wire/wire_codec.h). The
// load generator then replays them, changing only the worker id and the weight version.
//
// Thread safety: free functions and plain values; a RecordedPush is used by one thread.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/net/actor_critic_net.h"
#include "common/training/train_options.h"
#include "common/wire/wire_codec.h"
#include "proto/taxirl.pb.h"
#include "worker/rules/actor_critic.h"
#include "worker/rules/rollout_sum.h"

namespace taxirl::bench {

// One real push, ready to be re-stamped and serialized.
struct RecordedPush {
  wire::Envelope envelope;  // a GradientPush
  int64_t env_steps = 0;
};

// `count` consecutive pushes of the rule `options` describes (a3c: rollouts_per_push
// rollouts of t_max steps of one environment, summed by worker/rules/rollout_sum.h), from the
// initial weights of `seed`, encoded as taxi-worker encodes them.
inline std::vector<RecordedPush> RecordRealPushes(const TrainOptions& options, int count,
                                                  uint64_t seed, GradientEncoding encoding) {
  const NetworkShape shape = options.network_shape();
  ActorCritic rule(ActorCriticOptionsFrom(options), shape, options.game, seed);
  ActorCriticNet net(shape, 1);
  net.Initialize(seed);
  std::vector<RecordedPush> pushes(static_cast<size_t>(count));
  const RolloutRule one_rollout = [&rule](std::span<const float> weights, RolloutGradient* out) {
    rule.ComputeGradient(weights, out);
  };
  RolloutGradient rollout, scratch;
  for (RecordedPush& recorded : pushes) {
    SumRollouts(one_rollout, std::span<const float>(net.parameters().data(), net.num_parameters()),
                options.rollouts_per_push, &scratch, &rollout);
    wire::GradientPush* push = recorded.envelope.mutable_gradient_push();
    push->set_want_weights(true);
    EncodeGradient(shape, rollout.gradient, encoding, push);
    push->mutable_counters()->set_env_steps(rollout.env_steps);
    push->mutable_counters()->set_episodes(rollout.episodes_finished);
    push->mutable_counters()->set_sum_of_returns(rollout.episode_return_sum);
    recorded.env_steps = rollout.env_steps;
  }
  return pushes;
}

// The bytes of the weights a learner sends back (the bare server answers with this many).
inline size_t WeightsReplyBytes(const TrainOptions& options) {
  wire::Envelope envelope;
  const int64_t n = options.network_shape().num_parameters();
  EncodeWeights(Eigen::VectorXf::Constant(n, 0.5f), 1, envelope.mutable_weights_reply());
  return EncodeEnvelope(&envelope).size();
}

inline std::string RegisterFrame(const std::string& worker_id, uint64_t seed) {
  wire::Envelope envelope;
  envelope.mutable_register_()->set_worker_id(worker_id);
  envelope.mutable_register_()->set_seed(seed);
  return EncodeEnvelope(&envelope);
}

// Stamps the sender and the version of the weights it holds (its gradient was computed
// from them: a load client computes nothing), and serializes.
inline void PushFrame(RecordedPush* recorded, const std::string& worker_id, uint64_t held_version,
                      std::string* frame) {
  wire::GradientPush* push = recorded->envelope.mutable_gradient_push();
  push->set_worker_id(worker_id);
  push->set_version(held_version);
  push->set_held_version(held_version);
  EncodeEnvelope(&recorded->envelope, frame);
}

// What one frame from the learner means to a load client. A client answered with an Ack
// sends its next push at once, unless weights_follow: then after the weights frame (kWeights),
// as taxi-worker does.
struct LearnerReply {
  enum class Kind { kRegistered, kAck, kWeights, kStop, kError, kOther, kUnreadable };
  Kind kind = Kind::kUnreadable;
  bool applied = false;                     // kAck: the gradient was applied
  bool stale = false;                       // kAck: rejected as too old
  bool stop = false;                        // training is over
  bool weights_follow = false;              // kAck: a weights frame comes next
  std::optional<uint64_t> weights_version;  // the version of weights this frame carries
  std::string error;                        // kError: the learner's message
};

inline LearnerReply ReadLearnerReply(std::string_view frame, wire::Envelope* scratch) {
  LearnerReply reply;
  if (!DecodeEnvelope(frame, scratch).ok()) return reply;
  switch (scratch->body_case()) {
    case wire::Envelope::kRegisterReply:
      reply.kind = LearnerReply::Kind::kRegistered;
      break;
    case wire::Envelope::kAck:
      reply.kind = LearnerReply::Kind::kAck;
      reply.applied = scratch->ack().verdict() == wire::Ack::VERDICT_APPLIED;
      reply.stale = scratch->ack().verdict() == wire::Ack::VERDICT_STALE;
      reply.weights_follow = scratch->ack().weights_follow();
      break;
    case wire::Envelope::kWeightsReply:
      reply.kind = LearnerReply::Kind::kWeights;
      reply.weights_version = scratch->weights_reply().version();
      break;
    case wire::Envelope::kStop:
      reply.kind = LearnerReply::Kind::kStop;
      reply.stop = true;
      break;
    case wire::Envelope::kError:
      reply.kind = LearnerReply::Kind::kError;
      reply.error = scratch->error().message();
      break;
    default:
      reply.kind = LearnerReply::Kind::kOther;  // heartbeats
  }
  return reply;
}

}  // namespace taxirl::bench
