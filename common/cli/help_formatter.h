// The layout of every program's --help: options under their group's heading, each with a
// short value name ("--gamma X", "--game {classic,three}", "--time-limit N in [1,
// 1000000]") instead of CLI11's type names and per-option environment names, the default
// and any exclusion after the description, and the text wrapped at 100 columns.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>

namespace taxirl::cli {

std::shared_ptr<CLI::Formatter> MakeHelpFormatter();

}  // namespace taxirl::cli
