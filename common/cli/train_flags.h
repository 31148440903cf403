// The command-line flags of TrainOptions (common/training/train_options.h): the command layer's
// side of the struct, so the options, the codec and the checkpoint headers need not know
// CLI11.
#pragma once

#include <CLI/CLI.hpp>

#include "common/training/train_options.h"

namespace taxirl {

// Adds every TrainOptions field as an option of `app` (with cli::AddGameOptions for the
// game), bound to `options`, which must outlive `app`. Does not add --config or --quiet
// (cli::AddStandardOptions does).
void AddTrainOptions(CLI::App* app, TrainOptions* options);

}  // namespace taxirl
