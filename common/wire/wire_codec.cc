#include "common/wire/wire_codec.h"

#include <cmath>
#include <cstring>
#include <vector>

namespace taxirl {
namespace {

bool AllFinite(const float* values, int64_t n) {
  // A float is NaN or infinite when its exponent bits are all ones. An OR over integers has
  // no order to keep, so the compiler vectorises it; a float sum (x * 0 is NaN exactly when
  // x is not finite) is one serial chain of adds, about 4 cycles a value.
  constexpr uint32_t kExponent = 0x7f800000u;
  uint32_t non_finite = 0;
  for (int64_t i = 0; i < n; ++i) {
    uint32_t bits;
    std::memcpy(&bits, values + i, sizeof(bits));
    non_finite |= static_cast<uint32_t>((bits & kExponent) == kExponent);
  }
  return non_finite == 0;
}

void CopyInto(const Eigen::VectorXf& source, int64_t begin, int64_t end,
              google::protobuf::RepeatedField<float>* out) {
  const int64_t old_size = out->size();
  out->Resize(static_cast<int>(old_size + end - begin), 0.0f);
  if (end > begin) {
    std::memcpy(out->mutable_data() + old_size, source.data() + begin,
                sizeof(float) * static_cast<size_t>(end - begin));
  }
}

}  // namespace

void EncodeEnvelope(wire::Envelope* envelope, std::string* frame) {
  envelope->set_protocol_version(kProtocolVersion);
  envelope->SerializeToString(frame);
}

std::string EncodeEnvelope(wire::Envelope* envelope) {
  std::string frame;
  EncodeEnvelope(envelope, &frame);
  return frame;
}

Status DecodeEnvelope(std::string_view frame, wire::Envelope* envelope) {
  envelope->Clear();
  if (frame.empty()) return Status::Corruption("wanted a wire envelope, got an empty frame");
  if (!envelope->ParseFromArray(frame.data(), static_cast<int>(frame.size()))) {
    return Status::Corruption("wanted a wire envelope, got " + std::to_string(frame.size()) +
                              " bytes that do not parse");
  }
  if (envelope->protocol_version() != kProtocolVersion) {
    return Status::FailedPrecondition("wanted protocol version " +
                                      std::to_string(kProtocolVersion) + ", got " +
                                      std::to_string(envelope->protocol_version()));
  }
  if (envelope->body_case() == wire::Envelope::BODY_NOT_SET) {
    return Status::Corruption("wanted a message in the envelope, got none");
  }
  return Status::Ok();
}

std::string EncodeError(wire::Error::Code code, const std::string& message) {
  wire::Envelope envelope;
  wire::Error* error = envelope.mutable_error();
  error->set_code(code);
  error->set_message(message);
  error->set_supported_protocol_version(kProtocolVersion);
  return EncodeEnvelope(&envelope);
}

void TrainOptionsToWire(const TrainOptions& options, wire::TrainOptions* out) {
  out->set_algorithm(std::string(AlgorithmName(options.algorithm)));
  out->set_gamma(options.gamma);
  out->set_t_max(options.t_max);
  out->set_a2c_envs(options.a2c_envs);
  out->set_a2c_steps(options.a2c_steps);
  out->set_vpg_episodes(options.vpg_episodes);
  out->set_vpg_learned_baseline(options.vpg_baseline == Baseline::kLearned);
  out->set_entropy_beta(options.entropy_beta);
  out->set_value_coefficient(options.value_coefficient);
  out->set_reward_scale(options.reward_scale);
  out->set_masking(MaskingToProto(options.masking));
  out->set_rollouts_per_push(options.rollouts_per_push);
  out->set_pushes_in_flight(options.pushes_in_flight);
  out->set_actor_envs(options.actor_envs);
  out->set_unroll(options.unroll);
}

Status TrainOptionsFromWire(const wire::TrainOptions& in, TrainOptions* options) {
  bool known = false;
  std::string names;
  for (Algorithm algorithm : kAllAlgorithms) {
    if (in.algorithm() == AlgorithmName(algorithm)) {
      options->algorithm = algorithm;
      known = true;
    }
    names += (names.empty() ? "" : ", ") + std::string(AlgorithmName(algorithm));
  }
  if (!known) {
    return Status::InvalidArgument("wanted algorithm " + names + ", got '" + in.algorithm() + "'");
  }
  options->gamma = in.gamma();
  options->t_max = in.t_max();
  options->a2c_envs = in.a2c_envs();
  options->a2c_steps = in.a2c_steps();
  options->vpg_episodes = in.vpg_episodes();
  options->vpg_baseline = in.vpg_learned_baseline() ? Baseline::kLearned : Baseline::kNone;
  options->entropy_beta = in.entropy_beta();
  options->value_coefficient = in.value_coefficient();
  options->reward_scale = in.reward_scale();
  auto masking = MaskingFromProto(in.masking());
  if (!masking.ok()) return masking.status();
  options->masking = *masking;
  options->rollouts_per_push = in.rollouts_per_push();
  options->pushes_in_flight = in.pushes_in_flight();
  // Absent (0) from a learner that sends no experience run: the defaults stand.
  if (in.actor_envs() != 0) options->actor_envs = in.actor_envs();
  if (in.unroll() != 0) options->unroll = in.unroll();
  return options->Validate();
}

std::shared_ptr<const std::string> EncodeWeightsFrame(const Eigen::VectorXf& weights,
                                                      uint64_t version) {
  wire::Envelope envelope;
  EncodeWeights(weights, version, envelope.mutable_weights_reply());
  auto frame = std::make_shared<std::string>();
  EncodeEnvelope(&envelope, frame.get());
  return frame;
}

void EncodeWeights(const Eigen::VectorXf& weights, uint64_t version, wire::WeightsReply* out) {
  out->set_version(version);
  out->clear_weights();
  CopyInto(weights, 0, weights.size(), out->mutable_weights());
}

Status DecodeWeights(const wire::WeightsReply& in, int64_t num_parameters,
                     Eigen::VectorXf* weights) {
  if (in.weights_size() != num_parameters) {
    return Status::InvalidArgument("wanted " + std::to_string(num_parameters) + " weights, got " +
                                   std::to_string(in.weights_size()));
  }
  if (!AllFinite(in.weights().data(), num_parameters)) {
    return Status::InvalidArgument("wanted finite weights, got NaN or infinity");
  }
  weights->resize(num_parameters);
  std::memcpy(weights->data(), in.weights().data(), sizeof(float) * num_parameters);
  return Status::Ok();
}

void EncodeGradient(const NetworkShape& shape, const Eigen::VectorXf& gradient,
                    GradientEncoding encoding, wire::GradientPush* out) {
  out->clear_dense();
  out->clear_sparse();
  const int64_t offset = shape.weight_offset(0);
  const int column_width = shape.hidden.front();
  const int num_columns = shape.input_width();
  const int64_t matrix_end = offset + int64_t{column_width} * num_columns;
  if (encoding == GradientEncoding::kSparseWhenSmaller) {
    std::vector<int> touched;
    for (int column = 0; column < num_columns; ++column) {
      const float* values = gradient.data() + offset + int64_t{column} * column_width;
      for (int i = 0; i < column_width; ++i) {
        if (values[i] != 0.0f) {
          touched.push_back(column);
          break;
        }
      }
    }
    // One int32 per column on top of its floats: sparse only when that is smaller.
    if (static_cast<int64_t>(touched.size()) * (column_width + 1) <
        int64_t{column_width} * num_columns) {
      wire::SparseRows* sparse = out->mutable_sparse();
      sparse->set_offset(offset);
      sparse->set_row_width(column_width);
      sparse->set_num_rows(num_columns);
      for (int column : touched) {
        sparse->add_rows(column);
        const int64_t begin = offset + int64_t{column} * column_width;
        CopyInto(gradient, begin, begin + column_width, sparse->mutable_values());
      }
      CopyInto(gradient, 0, offset, out->mutable_dense());
      CopyInto(gradient, matrix_end, gradient.size(), out->mutable_dense());
      return;
    }
  }
  CopyInto(gradient, 0, gradient.size(), out->mutable_dense());
}

Status DecodeGradient(const NetworkShape& shape, const wire::GradientPush& in,
                      Eigen::VectorXf* gradient) {
  const int64_t num_parameters = shape.num_parameters();
  gradient->resize(num_parameters);
  if (!in.has_sparse()) {
    if (in.dense_size() != num_parameters) {
      return Status::InvalidArgument("wanted a gradient of " + std::to_string(num_parameters) +
                                     " floats, got " + std::to_string(in.dense_size()));
    }
    if (!AllFinite(in.dense().data(), num_parameters)) {
      return Status::InvalidArgument("wanted a finite gradient, got NaN or infinity");
    }
    std::memcpy(gradient->data(), in.dense().data(), sizeof(float) * num_parameters);
    return Status::Ok();
  }

  const wire::SparseRows& sparse = in.sparse();
  const int64_t offset = shape.weight_offset(0);
  const int column_width = shape.hidden.front();
  const int num_columns = shape.input_width();
  if (sparse.offset() != offset || sparse.row_width() != column_width ||
      sparse.num_rows() != num_columns) {
    return Status::InvalidArgument(
        "wanted sparse rows of the first layer (offset " + std::to_string(offset) + ", width " +
        std::to_string(column_width) + ", " + std::to_string(num_columns) + " rows), got offset " +
        std::to_string(sparse.offset()) + ", width " + std::to_string(sparse.row_width()) + ", " +
        std::to_string(sparse.num_rows()) + " rows");
  }
  const int64_t matrix_size = int64_t{column_width} * num_columns;
  if (in.dense_size() != num_parameters - matrix_size) {
    return Status::InvalidArgument("wanted " + std::to_string(num_parameters - matrix_size) +
                                   " dense floats beside the sparse rows, got " +
                                   std::to_string(in.dense_size()));
  }
  if (sparse.values_size() != int64_t{sparse.rows_size()} * column_width) {
    return Status::InvalidArgument("wanted " + std::to_string(sparse.rows_size()) + " rows of " +
                                   std::to_string(column_width) + " values, got " +
                                   std::to_string(sparse.values_size()) + " values");
  }
  int previous = -1;
  for (int row : sparse.rows()) {
    if (row <= previous || row >= num_columns) {
      return Status::InvalidArgument("wanted ascending sparse rows in [0, " +
                                     std::to_string(num_columns) + "), got " + std::to_string(row) +
                                     " after " + std::to_string(previous));
    }
    previous = row;
  }
  if (!AllFinite(in.dense().data(), in.dense_size()) ||
      !AllFinite(sparse.values().data(), sparse.values_size())) {
    return Status::InvalidArgument("wanted a finite gradient, got NaN or infinity");
  }
  float* out = gradient->data();
  std::memcpy(out, in.dense().data(), sizeof(float) * offset);
  std::memcpy(out + offset + matrix_size, in.dense().data() + offset,
              sizeof(float) * (num_parameters - offset - matrix_size));
  std::memset(out + offset, 0, sizeof(float) * matrix_size);
  for (int i = 0; i < sparse.rows_size(); ++i) {
    std::memcpy(out + offset + int64_t{sparse.rows(i)} * column_width,
                sparse.values().data() + int64_t{i} * column_width, sizeof(float) * column_width);
  }
  return Status::Ok();
}

Status CheckCounters(const wire::RolloutCounters& counters) {
  if (counters.env_steps() < 0 || counters.episodes() < 0 ||
      !std::isfinite(counters.sum_of_returns())) {
    return Status::InvalidArgument(
        "wanted non-negative step and episode counts and a finite "
        "return sum, got " +
        std::to_string(counters.env_steps()) + ", " + std::to_string(counters.episodes()) + ", " +
        std::to_string(counters.sum_of_returns()));
  }
  return Status::Ok();
}

}  // namespace taxirl
