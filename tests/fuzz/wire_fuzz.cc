// libFuzzer target: one frame from a peer through the learner's receive path:
// the envelope, then every message kind through the codec's checks, against a small classic
// network (and, for experience pushes, an IMPALA run of 2 segments of 5 steps, the size of
// the seed corpus's experience.bin). Nothing may crash, abort or read out of bounds (ASan+UBSan
// build).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "common/training/train_options.h"
#include "common/wire/experience_codec.h"
#include "common/wire/wire_codec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace taxirl;
  static const TrainOptions kOptions = [] {
    TrainOptions options;
    options.game.game = Game::kClassic;
    options.hidden = {16};
    options.algorithm = Algorithm::kImpala;
    options.actor_envs = 2;
    options.unroll = 5;
    options.game.time_limit = 4;
    return options;
  }();
  static const NetworkShape kShape = kOptions.network_shape();
  wire::Envelope envelope;
  const std::string_view frame(reinterpret_cast<const char*>(data), size);
  if (!DecodeEnvelope(frame, &envelope).ok()) return 0;
  if (envelope.has_gradient_push()) {
    Eigen::VectorXf gradient;
    (void)DecodeGradient(kShape, envelope.gradient_push(), &gradient);
    (void)CheckCounters(envelope.gradient_push().counters());
  }
  if (envelope.has_experience_push()) {
    ExperienceBatch batch;
    (void)DecodeExperience(envelope.experience_push(), kOptions, &batch);
    (void)CheckCounters(envelope.experience_push().counters());
  }
  if (envelope.has_weights_reply()) {
    Eigen::VectorXf weights;
    (void)DecodeWeights(envelope.weights_reply(), kShape.num_parameters(), &weights);
  }
  if (envelope.has_register_reply()) {
    const wire::RegisterReply& reply = envelope.register_reply();
    (void)GameFromProto(reply.game());
    (void)ShapeFromProto(reply.shape(), Game::kClassic);
    TrainOptions options = kOptions;
    (void)TrainOptionsFromWire(reply.train_options(), &options);
  }
  return 0;
}
