#include "common/files/checkpoint.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string_view>
#include <utility>

#include "common/base/crc32c.h"
#include "common/base/format.h"
#include "common/wire/shared_proto.h"
#include "proto/checkpoint.pb.h"

namespace taxirl {
namespace {

namespace pb = ::taxirl::checkpoint;

// --- Little-endian header fields -------------------------------------------------------------

void PutUint32(uint32_t value, char* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((value >> (8 * i)) & 0xFF);
}
void PutUint64(uint64_t value, char* out) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((value >> (8 * i)) & 0xFF);
}
uint32_t GetUint32(const char* in) {
  uint32_t value = 0;
  for (int i = 0; i < 4; ++i)
    value |= static_cast<uint32_t>(static_cast<uint8_t>(in[i])) << (8 * i);
  return value;
}
uint64_t GetUint64(const char* in) {
  uint64_t value = 0;
  for (int i = 0; i < 8; ++i)
    value |= static_cast<uint64_t>(static_cast<uint8_t>(in[i])) << (8 * i);
  return value;
}

constexpr size_t kVersionOffset = 8;
constexpr size_t kChecksumOffset = 12;
constexpr size_t kLengthOffset = 16;

std::string Hex32(uint32_t value) {
  char buffer[11];
  std::snprintf(buffer, sizeof buffer, "0x%08X", value);
  return buffer;
}

// Printable form of the first bytes of a file that is not a checkpoint.
std::string Printable(std::span<const char> bytes) {
  std::string text;
  for (char c : bytes) {
    if (c >= 0x20 && c < 0x7F) {
      text += c;
    } else {
      char escaped[5];
      std::snprintf(escaped, sizeof escaped, "\\x%02X", static_cast<uint8_t>(c));
      text += escaped;
    }
  }
  return text;
}

// --- Names of the enumerations --------------------------------------------------------------

constexpr OptimizerKind kOptimizerKinds[] = {OptimizerKind::kRmsProp, OptimizerKind::kAdam,
                                             OptimizerKind::kSgd};

// The names of the optimiser's state vectors in the file, in Optimizer::state() order.
std::vector<std::string> SlotNames(OptimizerKind kind) {
  switch (kind) {
    case OptimizerKind::kRmsProp:
      return {"square_average"};
    case OptimizerKind::kAdam:
      return {"first_moment", "second_moment"};
    case OptimizerKind::kSgd:
      return {};
  }
  return {};
}

// --- Invariants -----------------------------------------------------------------------------

bool AllFinite(const Eigen::VectorXf& values) { return values.allFinite(); }

// Index of the first value that is not finite, for the error message.
Eigen::Index FirstNonFinite(const Eigen::VectorXf& values) {
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) return i;
  }
  return -1;
}

std::string DescribeValue(float value) {
  if (std::isnan(value)) return "NaN";
  return value > 0 ? "+inf" : "-inf";
}

// The checks that both a checkpoint to save and one loaded must pass.
Status CheckConsistent(const Checkpoint& checkpoint) {
  if (Status status = checkpoint.game.Validate(); !status.ok()) {
    return Status::InvalidArgument("game config: " + status.message());
  }
  if (!(checkpoint.gamma > 0.0 && checkpoint.gamma < 1.0)) {
    return Status::InvalidArgument("gamma: required in (0, 1), got " +
                                   ShortNumber(checkpoint.gamma));
  }
  if (Status status = checkpoint.shape.Validate(); !status.ok()) {
    return Status::InvalidArgument("network shape: " + status.message());
  }
  if (checkpoint.shape.game != checkpoint.game.game) {
    return Status::InvalidArgument(
        "the network shape is for game '" + std::string(GameName(checkpoint.shape.game)) +
        "' but the config for game '" + std::string(GameName(checkpoint.game.game)) + "'");
  }
  const int64_t num_parameters = checkpoint.shape.num_parameters();
  if (checkpoint.weights.size() != num_parameters) {
    return Status::InvalidArgument("weights: required " + std::to_string(num_parameters) +
                                   " floats for " + checkpoint.shape.Describe() + ", got " +
                                   std::to_string(checkpoint.weights.size()));
  }
  if (!AllFinite(checkpoint.weights)) {
    const Eigen::Index index = FirstNonFinite(checkpoint.weights);
    return Status::InvalidArgument("weights: required finite values, got " +
                                   DescribeValue(checkpoint.weights[index]) + " at index " +
                                   std::to_string(index));
  }
  const OptimizerSnapshot& optimizer = checkpoint.optimizer;
  const std::string optimizer_name(OptimizerName(optimizer.kind));
  const int expected_vectors = Optimizer::StateVectors(optimizer.kind);
  if (static_cast<int>(optimizer.state.size()) != expected_vectors) {
    return Status::InvalidArgument("optimizer state: " + optimizer_name + " requires " +
                                   std::to_string(expected_vectors) + " vectors, got " +
                                   std::to_string(optimizer.state.size()));
  }
  const std::vector<std::string> slot_names = SlotNames(optimizer.kind);
  for (size_t i = 0; i < optimizer.state.size(); ++i) {
    const Eigen::VectorXf& slot = optimizer.state[i];
    if (slot.size() != num_parameters) {
      return Status::InvalidArgument("optimizer state '" + slot_names[i] + "': required " +
                                     std::to_string(num_parameters) + " floats, got " +
                                     std::to_string(slot.size()));
    }
    if (!AllFinite(slot)) {
      const Eigen::Index index = FirstNonFinite(slot);
      return Status::InvalidArgument(
          "optimizer state '" + slot_names[i] + "': required finite values, got " +
          DescribeValue(slot[index]) + " at index " + std::to_string(index));
    }
  }
  if (optimizer.steps < 0) {
    return Status::InvalidArgument("optimizer steps: required >= 0, got " +
                                   std::to_string(optimizer.steps));
  }
  const CheckpointCounters& counters = checkpoint.counters;
  if (counters.env_steps < 0 || counters.episodes < 0 || counters.updates < 0 ||
      counters.rejected_stale < 0 || counters.rejected_invalid < 0 ||
      !std::isfinite(counters.episode_return_sum) || !(counters.seconds >= 0.0) ||
      !std::isfinite(counters.seconds)) {
    return Status::InvalidArgument(
        "counters: required non-negative and finite, got env_steps " +
        std::to_string(counters.env_steps) + ", episodes " + std::to_string(counters.episodes) +
        ", updates " + std::to_string(counters.updates) + ", rejected_stale " +
        std::to_string(counters.rejected_stale) + ", rejected_invalid " +
        std::to_string(counters.rejected_invalid) + ", episode_return_sum " +
        ShortNumber(counters.episode_return_sum) + ", seconds " + ShortNumber(counters.seconds));
  }
  if (checkpoint.weight_version < 0) {
    return Status::InvalidArgument("weight version: required >= 0, got " +
                                   std::to_string(checkpoint.weight_version));
  }
  return Status::Ok();
}

std::string DescribeGameMismatch(const GameConfig& got, const GameConfig& wanted) {
  std::vector<std::string> differences;
  if (got.game != wanted.game) {
    differences.push_back("game " + std::string(GameName(got.game)) + " instead of " +
                          std::string(GameName(wanted.game)));
  }
  if (got.move_success_probability != wanted.move_success_probability) {
    differences.push_back("move success probability " + ShortNumber(got.move_success_probability) +
                          " instead of " + ShortNumber(wanted.move_success_probability));
  }
  if (got.rewards.step != wanted.rewards.step) {
    differences.push_back("step reward " + ShortNumber(got.rewards.step) + " instead of " +
                          ShortNumber(wanted.rewards.step));
  }
  if (got.rewards.delivery != wanted.rewards.delivery) {
    differences.push_back("delivery reward " + ShortNumber(got.rewards.delivery) + " instead of " +
                          ShortNumber(wanted.rewards.delivery));
  }
  if (got.rewards.illegal != wanted.rewards.illegal) {
    differences.push_back("illegal reward " + ShortNumber(got.rewards.illegal) + " instead of " +
                          ShortNumber(wanted.rewards.illegal));
  }
  if (got.time_limit != wanted.time_limit) {
    differences.push_back("time limit " + std::to_string(got.time_limit) + " instead of " +
                          std::to_string(wanted.time_limit));
  }
  std::string text;
  for (const std::string& difference : differences) {
    text += (text.empty() ? "" : ", ") + difference;
  }
  return text;
}

// --- Struct <-> message ---------------------------------------------------------------------

void CopyFloats(const Eigen::VectorXf& values, google::protobuf::RepeatedField<float>* out) {
  out->Resize(static_cast<int>(values.size()), 0.0f);
  if (values.size() > 0) {
    std::memcpy(out->mutable_data(), values.data(), sizeof(float) * values.size());
  }
}

Eigen::VectorXf ToVector(const google::protobuf::RepeatedField<float>& values) {
  Eigen::VectorXf vector(values.size());
  if (values.size() > 0) std::memcpy(vector.data(), values.data(), sizeof(float) * values.size());
  return vector;
}

void ToProto(const Checkpoint& checkpoint, pb::Checkpoint* message) {
  GameToProto(checkpoint.game, message->mutable_game());
  message->set_gamma(checkpoint.gamma);
  message->set_seed(checkpoint.seed);
  message->set_algorithm(std::string(AlgorithmName(checkpoint.algorithm)));
  message->set_masking(MaskingToProto(checkpoint.masking));
  for (const auto& [name, value] : checkpoint.options) (*message->mutable_options())[name] = value;

  ShapeToProto(checkpoint.shape, message->mutable_shape());
  CopyFloats(checkpoint.weights, message->mutable_weights());

  pb::OptimizerState* optimizer = message->mutable_optimizer();
  optimizer->set_algorithm(std::string(OptimizerName(checkpoint.optimizer.kind)));
  optimizer->set_step(checkpoint.optimizer.steps);
  const std::vector<std::string> slot_names = SlotNames(checkpoint.optimizer.kind);
  for (size_t i = 0; i < checkpoint.optimizer.state.size(); ++i) {
    pb::NamedVector* slot = optimizer->add_slots();
    slot->set_name(slot_names[i]);
    CopyFloats(checkpoint.optimizer.state[i], slot->mutable_values());
  }
  message->set_weight_version(checkpoint.weight_version);

  pb::Counters* counters = message->mutable_counters();
  counters->set_env_steps(checkpoint.counters.env_steps);
  counters->set_episodes(checkpoint.counters.episodes);
  counters->set_updates(checkpoint.counters.updates);
  counters->set_rejected_stale(checkpoint.counters.rejected_stale);
  counters->set_rejected_invalid(checkpoint.counters.rejected_invalid);
  counters->set_episode_return_sum(checkpoint.counters.episode_return_sum);
  counters->set_seconds(checkpoint.counters.seconds);
  for (const NamedRngState& rng : checkpoint.rng_states) {
    pb::RngState* state = message->add_rng_states();
    state->set_name(rng.name);
    for (uint64_t word : rng.state) state->add_words(word);
  }
}

// The member of `values` that `name_of` names `name`; nullopt when none is.
template <typename T, size_t N>
std::optional<T> ByName(const T (&values)[N], std::string_view (*name_of)(T),
                        const std::string& name) {
  for (T value : values) {
    if (name == name_of(value)) return value;
  }
  return std::nullopt;
}

Result<OptimizerSnapshot> OptimizerFromProto(const pb::OptimizerState& optimizer) {
  OptimizerSnapshot snapshot;
  const std::optional<OptimizerKind> kind =
      ByName(kOptimizerKinds, OptimizerName, optimizer.algorithm());
  if (!kind) {
    return Status::InvalidArgument("optimizer: required rmsprop, adam or sgd, got '" +
                                   optimizer.algorithm() + "'");
  }
  snapshot.kind = *kind;
  snapshot.steps = optimizer.step();
  const std::vector<std::string> slot_names = SlotNames(snapshot.kind);
  if (optimizer.slots_size() != static_cast<int>(slot_names.size())) {
    return Status::InvalidArgument("optimizer state: " + optimizer.algorithm() + " requires " +
                                   std::to_string(slot_names.size()) + " vectors, got " +
                                   std::to_string(optimizer.slots_size()));
  }
  for (int i = 0; i < optimizer.slots_size(); ++i) {
    if (optimizer.slots(i).name() != slot_names[i]) {
      return Status::InvalidArgument("optimizer state vector " + std::to_string(i) +
                                     ": required '" + slot_names[i] + "', got '" +
                                     optimizer.slots(i).name() + "'");
    }
    snapshot.state.push_back(ToVector(optimizer.slots(i).values()));
  }
  return snapshot;
}

CheckpointCounters CountersFromProto(const pb::Counters& counters) {
  CheckpointCounters out;
  out.env_steps = counters.env_steps();
  out.episodes = counters.episodes();
  out.updates = counters.updates();
  out.rejected_stale = counters.rejected_stale();
  out.rejected_invalid = counters.rejected_invalid();
  out.episode_return_sum = counters.episode_return_sum();
  out.seconds = counters.seconds();
  return out;
}

Result<std::vector<NamedRngState>> RngStatesFromProto(
    const google::protobuf::RepeatedPtrField<pb::RngState>& states) {
  std::vector<NamedRngState> out;
  for (const pb::RngState& state : states) {
    if (state.words_size() != 4) {
      return Status::InvalidArgument("random stream '" + state.name() +
                                     "': required 4 state words, got " +
                                     std::to_string(state.words_size()));
    }
    NamedRngState rng;
    rng.name = state.name();
    for (int i = 0; i < 4; ++i) rng.state[i] = state.words(i);
    out.push_back(std::move(rng));
  }
  return out;
}

// Decodes the enumerations and repeated fields; CheckConsistent() checks the rest.
Result<Checkpoint> FromProto(const pb::Checkpoint& message) {
  Checkpoint checkpoint;
  auto game = GameFromProto(message.game());
  if (!game.ok()) return Status::InvalidArgument("game config: " + game.status().message());
  checkpoint.game = *game;
  checkpoint.gamma = message.gamma();
  checkpoint.seed = message.seed();
  const std::optional<Algorithm> algorithm =
      ByName(kAllAlgorithms, AlgorithmName, message.algorithm());
  if (!algorithm) {
    return Status::InvalidArgument("algorithm: required a3c, a2c, vpg or impala, got '" +
                                   message.algorithm() + "'");
  }
  checkpoint.algorithm = *algorithm;
  auto masking = MaskingFromProto(message.masking());
  if (!masking.ok()) return masking.status();
  checkpoint.masking = *masking;
  checkpoint.options.insert(message.options().begin(), message.options().end());

  auto shape = ShapeFromProto(message.shape(), checkpoint.game.game);
  if (!shape.ok()) return shape.status();
  checkpoint.shape = *shape;
  checkpoint.weights = ToVector(message.weights());
  auto optimizer = OptimizerFromProto(message.optimizer());
  if (!optimizer.ok()) return optimizer.status();
  checkpoint.optimizer = std::move(*optimizer);
  if (message.weight_version() > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
    return Status::InvalidArgument("weight version: required < 2^63, got " +
                                   std::to_string(message.weight_version()));
  }
  checkpoint.weight_version = static_cast<int64_t>(message.weight_version());
  checkpoint.counters = CountersFromProto(message.counters());
  auto rng_states = RngStatesFromProto(message.rng_states());
  if (!rng_states.ok()) return rng_states.status();
  checkpoint.rng_states = std::move(*rng_states);
  return checkpoint;
}

}  // namespace

Checkpoint MakeCheckpoint(const TrainOptions& options, Eigen::VectorXf weights,
                          std::vector<Eigen::VectorXf> optimizer_state, int64_t optimizer_steps,
                          int64_t weight_version, const CheckpointCounters& counters,
                          std::vector<NamedRngState> rng_states) {
  Checkpoint checkpoint;
  checkpoint.algorithm = options.algorithm;
  checkpoint.game = options.game;
  checkpoint.gamma = options.gamma;
  checkpoint.seed = options.seed;
  checkpoint.masking = options.masking;
  checkpoint.shape = options.network_shape();
  checkpoint.weights = std::move(weights);
  checkpoint.optimizer.kind = options.optimizer;
  checkpoint.optimizer.steps = optimizer_steps;
  checkpoint.optimizer.state = std::move(optimizer_state);
  checkpoint.weight_version = weight_version;
  checkpoint.counters = counters;
  checkpoint.rng_states = std::move(rng_states);

  checkpoint.options = options.OptionValues();
  return checkpoint;
}

Result<std::string> SerializeCheckpoint(const Checkpoint& checkpoint) {
  if (Status status = CheckConsistent(checkpoint); !status.ok()) return status;
  pb::Checkpoint message;
  ToProto(checkpoint, &message);
  std::string bytes(kCheckpointHeaderSize, '\0');
  if (!message.AppendToString(&bytes)) {
    return Status::InvalidArgument("checkpoint does not serialize (larger than 2 GiB?)");
  }
  const std::span<const char> payload(bytes.data() + kCheckpointHeaderSize,
                                      bytes.size() - kCheckpointHeaderSize);
  std::memcpy(bytes.data(), kCheckpointMagic, sizeof kCheckpointMagic);
  PutUint32(kCheckpointFormatVersion, bytes.data() + kVersionOffset);
  PutUint32(Crc32c(payload), bytes.data() + kChecksumOffset);
  PutUint64(payload.size(), bytes.data() + kLengthOffset);
  return bytes;
}

Result<Checkpoint> ParseCheckpoint(std::span<const char> bytes, const std::string& origin,
                                   const CheckpointExpectations& expectations) {
  const std::string where = "checkpoint '" + origin + "': ";
  if (bytes.size() < kCheckpointHeaderSize) {
    return Status::Corruption(where + "truncated: " + std::to_string(bytes.size()) +
                              " bytes, but the header alone is " +
                              std::to_string(kCheckpointHeaderSize) + " bytes");
  }
  if (std::memcmp(bytes.data(), kCheckpointMagic, sizeof kCheckpointMagic) != 0) {
    return Status::Corruption(where + "not a taxirl checkpoint: it starts with \"" +
                              Printable(bytes.first(sizeof kCheckpointMagic)) +
                              "\", expected \"TAXIRLCK\"");
  }
  const uint32_t version = GetUint32(bytes.data() + kVersionOffset);
  if (version != kCheckpointFormatVersion) {
    return Status::InvalidArgument(where + "format version " + std::to_string(version) +
                                   ", but this build reads version " +
                                   std::to_string(kCheckpointFormatVersion));
  }
  const uint64_t length = GetUint64(bytes.data() + kLengthOffset);
  const uint64_t available = bytes.size() - kCheckpointHeaderSize;
  if (available < length) {
    return Status::Corruption(where + "truncated: the header announces a payload of " +
                              std::to_string(length) + " bytes, the file holds " +
                              std::to_string(available));
  }
  if (available > length) {
    return Status::Corruption(where + std::to_string(available - length) +
                              " unexpected bytes after the " + std::to_string(length) +
                              "-byte payload");
  }
  const std::span<const char> payload = bytes.subspan(kCheckpointHeaderSize);
  const uint32_t stored_checksum = GetUint32(bytes.data() + kChecksumOffset);
  const uint32_t checksum = Crc32c(payload);
  if (checksum != stored_checksum) {
    return Status::Corruption(where +
                              "checksum mismatch (the file is corrupt): the payload's "
                              "CRC-32C is " +
                              Hex32(checksum) + ", the header says " + Hex32(stored_checksum));
  }
  pb::Checkpoint message;
  if (payload.size() > static_cast<size_t>(std::numeric_limits<int>::max()) ||
      !message.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
    return Status::Corruption(where +
                              "the payload does not parse as a "
                              "taxirl.checkpoint.Checkpoint message");
  }
  Result<Checkpoint> checkpoint = FromProto(message);
  if (!checkpoint.ok()) return Status::InvalidArgument(where + checkpoint.status().message());
  if (Status status = CheckConsistent(*checkpoint); !status.ok()) {
    return Status::InvalidArgument(where + status.message());
  }
  if (expectations.game) {
    const std::string differences = DescribeGameMismatch(checkpoint->game, *expectations.game);
    if (!differences.empty()) {
      return Status::InvalidArgument(where + "trained on another game: " + differences +
                                     " (file: " + checkpoint->game.Describe() +
                                     "; expected: " + expectations.game->Describe() + ")");
    }
  }
  if (expectations.shape && !(checkpoint->shape == *expectations.shape)) {
    return Status::InvalidArgument(where + "another network shape: the file holds " +
                                   checkpoint->shape.Describe() + ", expected " +
                                   expectations.shape->Describe());
  }
  return checkpoint;
}

}  // namespace taxirl
