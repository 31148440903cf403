// How taxirl picks one action from a row of kNumActions numbers, everywhere: the tie rule
// of SPEC 5 (the lowest action index among the best) and drawing from probabilities.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/base/random.h"
#include "common/game/taxi_world.h"

namespace taxirl {

// Two values closer than this (relative to max(1, |best|)) are a tie: exact ties such as two
// equally short routes differ by rounding only, and the choice must not depend on it.
inline constexpr double kTieTolerance = 1e-9;

// Whether `value` ties with, or beats, the row's maximum `best`. An infinite maximum ties
// with itself (the tolerance of an infinity is NaN, which nothing reaches); NaN ties with
// nothing.
inline bool TiesWithBest(double value, double best) {
  return value == best || value >= best - kTieTolerance * std::max(1.0, std::abs(best));
}

// The greedy action of a row of action values: the lowest index that ties with the maximum.
// NaN values are left out (values that overflowed say nothing); a row of NaN only gives
// action 0. Never reads past the row.
inline int GreedyAction(const double* values) {
  double best = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < kNumActions; ++a) {
    if (values[a] > best) best = values[a];
  }
  for (int a = 0; a < kNumActions; ++a) {
    if (TiesWithBest(values[a], best)) return a;
  }
  return 0;
}

// An action drawn from `probabilities` (kNumActions entries summing to 1 up to rounding).
// Actions of probability 0 are never drawn, also when rounding leaves the cumulative sum
// short of 1: the last possible action takes that gap.
template <typename Probability>
int SampleAction(const Probability* probabilities, Rng* rng) {
  const Probability u = static_cast<Probability>(rng->UniformDouble());
  Probability cumulative = 0;
  int last_possible = 0;
  for (int a = 0; a < kNumActions; ++a) {
    if (probabilities[a] <= 0) continue;
    cumulative += probabilities[a];
    last_possible = a;
    if (u < cumulative) return a;
  }
  return last_possible;
}

}  // namespace taxirl
