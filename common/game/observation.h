// Observations for a network (SPEC 3).
//
// Both encodings are binary vectors, so an observation is given by its active units:
//   - onehot:   the state index, 500 or 1500 wide, one active unit;
//   - features: one-hots of row (5), column (5), passenger (5), destination (4) and, for
//     three passengers, delivered (3): 19 or 22 wide, 4 or 5 active units.
// The network's first layer sums the weight rows of the active units: for one-hot input
// that is a row gather, never a dense product.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include "common/game/taxi_world.h"

namespace taxirl {

enum class Encoding { kOneHot, kFeatures };
std::string_view EncodingName(Encoding encoding);  // "onehot" or "features"

inline constexpr int kMaxActiveUnits = 5;

struct SparseObservation {
  std::array<int32_t, kMaxActiveUnits> active;  // ascending unit indices
  int size = 0;
};

int ObservationWidth(Game game, Encoding encoding);
SparseObservation Observe(Game game, Encoding encoding, int state);
// Writes the dense 0/1 vector into out[0, ObservationWidth()).
void ObserveDense(Game game, Encoding encoding, int state, float* out);

}  // namespace taxirl
