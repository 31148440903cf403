// The greedy policy of a network on the grid, as text for the learner's report: one action
// symbol per cell (ActionSymbol) for a passenger waiting at R bound for B (the longest trip
// on the map), and for the same passenger aboard. Reentrant.
#pragma once

#include <Eigen/Core>
#include <string>

#include "common/training/train_options.h"

namespace taxirl {

// `weights` are a network of options.network_shape().
std::string PolicyGrid(const TrainOptions& options, const Eigen::VectorXf& weights);

}  // namespace taxirl
