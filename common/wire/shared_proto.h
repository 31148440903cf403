// The one conversion between the C++ game, network shape and masking and their messages
// in proto/shared.proto, which the wire codec (common/wire/wire_codec.h) and the checkpoint
// codec (common/files/checkpoint.h) both use. Reading checks every enumeration and, for a shape,
// that the derived sizes the message states match the ones the shape gives. Reentrant.
#pragma once

#include "common/base/status.h"
#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"
#include "proto/shared.pb.h"

namespace taxirl {

void GameToProto(const GameConfig& game, shared::GameConfig* out);
// The game, validated (GameConfig::Validate).
Result<GameConfig> GameFromProto(const shared::GameConfig& in);

void ShapeToProto(const NetworkShape& shape, shared::NetworkShape* out);
// The shape for `game`, validated, with the message's input width and parameter count
// checked against it.
Result<NetworkShape> ShapeFromProto(const shared::NetworkShape& in, Game game);

shared::Masking MaskingToProto(Masking masking);
Result<Masking> MaskingFromProto(shared::Masking in);

}  // namespace taxirl
