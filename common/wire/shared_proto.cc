#include "common/wire/shared_proto.h"

#include <string>

namespace taxirl {

void GameToProto(const GameConfig& game, shared::GameConfig* out) {
  out->set_game(game.game == Game::kClassic ? shared::GameConfig::GAME_CLASSIC
                                            : shared::GameConfig::GAME_THREE_PASSENGERS);
  out->set_move_success_probability(game.move_success_probability);
  out->set_step_reward(game.rewards.step);
  out->set_delivery_reward(game.rewards.delivery);
  out->set_illegal_reward(game.rewards.illegal);
  out->set_time_limit(game.time_limit);
}

Result<GameConfig> GameFromProto(const shared::GameConfig& in) {
  GameConfig game;
  switch (in.game()) {
    case shared::GameConfig::GAME_CLASSIC:
      game.game = Game::kClassic;
      break;
    case shared::GameConfig::GAME_THREE_PASSENGERS:
      game.game = Game::kThreePassengers;
      break;
    default:
      return Status::InvalidArgument("game: required classic or three, got enum value " +
                                     std::to_string(static_cast<int>(in.game())));
  }
  game.move_success_probability = in.move_success_probability();
  game.rewards.step = in.step_reward();
  game.rewards.delivery = in.delivery_reward();
  game.rewards.illegal = in.illegal_reward();
  game.time_limit = in.time_limit();
  if (Status status = game.Validate(); !status.ok()) return status;
  return game;
}

void ShapeToProto(const NetworkShape& shape, shared::NetworkShape* out) {
  out->set_encoding(shape.encoding == Encoding::kOneHot ? shared::NetworkShape::ENCODING_ONEHOT
                                                        : shared::NetworkShape::ENCODING_FEATURES);
  out->clear_hidden_widths();
  for (int width : shape.hidden) out->add_hidden_widths(width);
  out->set_activation(shape.activation == Activation::kTanh
                          ? shared::NetworkShape::ACTIVATION_TANH
                          : shared::NetworkShape::ACTIVATION_RELU);
  out->set_input_width(shape.input_width());
  out->set_num_parameters(shape.num_parameters());
}

Result<NetworkShape> ShapeFromProto(const shared::NetworkShape& in, Game game) {
  NetworkShape shape;
  shape.game = game;
  switch (in.encoding()) {
    case shared::NetworkShape::ENCODING_ONEHOT:
      shape.encoding = Encoding::kOneHot;
      break;
    case shared::NetworkShape::ENCODING_FEATURES:
      shape.encoding = Encoding::kFeatures;
      break;
    default:
      return Status::InvalidArgument(
          "network encoding: required onehot or features, got enum value " +
          std::to_string(static_cast<int>(in.encoding())));
  }
  switch (in.activation()) {
    case shared::NetworkShape::ACTIVATION_TANH:
      shape.activation = Activation::kTanh;
      break;
    case shared::NetworkShape::ACTIVATION_RELU:
      shape.activation = Activation::kRelu;
      break;
    default:
      return Status::InvalidArgument("network activation: required tanh or relu, got enum value " +
                                     std::to_string(static_cast<int>(in.activation())));
  }
  shape.hidden.assign(in.hidden_widths().begin(), in.hidden_widths().end());
  if (Status status = shape.Validate(); !status.ok()) {
    return Status::InvalidArgument("network shape: " + status.message());
  }
  // The stated derived sizes catch a peer or a file whose layout differs from this build's.
  if (in.input_width() != shape.input_width() || in.num_parameters() != shape.num_parameters()) {
    return Status::InvalidArgument(
        "network shape: stated as input width " + std::to_string(in.input_width()) + " and " +
        std::to_string(in.num_parameters()) + " parameters, but " + shape.Describe() +
        " has input width " + std::to_string(shape.input_width()) + " and " +
        std::to_string(shape.num_parameters()) + " parameters");
  }
  return shape;
}

shared::Masking MaskingToProto(Masking masking) {
  return masking == Masking::kOn ? shared::MASKING_ON : shared::MASKING_OFF;
}

Result<Masking> MaskingFromProto(shared::Masking in) {
  switch (in) {
    case shared::MASKING_ON:
      return Masking::kOn;
    case shared::MASKING_OFF:
      return Masking::kOff;
    default:
      return Status::InvalidArgument("masking: required on or off, got enum value " +
                                     std::to_string(static_cast<int>(in)));
  }
}

}  // namespace taxirl
