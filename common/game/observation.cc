#include "common/game/observation.h"

#include <algorithm>

namespace taxirl {

std::string_view EncodingName(Encoding encoding) {
  return encoding == Encoding::kOneHot ? "onehot" : "features";
}

int ObservationWidth(Game game, Encoding encoding) {
  if (encoding == Encoding::kOneHot) return NumStates(game);
  return game == Game::kThreePassengers ? 22 : 19;
}

SparseObservation Observe(Game game, Encoding encoding, int state) {
  SparseObservation obs;
  if (encoding == Encoding::kOneHot) {
    obs.active[obs.size++] = state;
    return obs;
  }
  const TaxiState s = DecodeState(state);
  obs.active[obs.size++] = s.row;
  obs.active[obs.size++] = 5 + s.col;
  obs.active[obs.size++] = 10 + s.passenger;
  obs.active[obs.size++] = 15 + s.destination;
  if (game == Game::kThreePassengers) obs.active[obs.size++] = 19 + s.delivered;
  return obs;
}

void ObserveDense(Game game, Encoding encoding, int state, float* out) {
  std::fill(out, out + ObservationWidth(game, encoding), 0.0f);
  const SparseObservation obs = Observe(game, encoding, state);
  for (int i = 0; i < obs.size; ++i) out[obs.active[i]] = 1.0f;
}

}  // namespace taxirl
