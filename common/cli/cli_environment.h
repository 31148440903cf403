// The TAXIRL_* environment variables of the command-line options (common/cli/cli.h): every
// long option `--max-steps` reads TAXIRL_MAX_STEPS, above its config-file line and below
// the command line. A container is configured this way, so a typo in a variable's name
// must not pass silently and an error must name the variable, not only the option.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "common/base/status.h"

namespace taxirl::cli {

// "TAXIRL_MAX_STEPS" for "max-steps".
std::string EnvironmentName(const std::string& long_option);

// Binds every long option of `app` (not --help, not --config) to its variable.
void BindEnvironment(CLI::App* app);

// Checks the environment against `app`'s bound options before CLI11 reads it: a TAXIRL_*
// variable no taxirl program reads is a warning on stderr (a typo would otherwise change
// nothing, silently); another program's is not (a container's one environment serves the
// learner and its health check: common/cli/program_variables.h). A list option's variable with
// an empty item (TAXIRL_HIDDEN=,,) is an error, as the same value is on the command line
// and in a config file.
[[nodiscard]] Status CheckEnvironment(const CLI::App& app);

// " (from TAXIRL_GAME=bogus)" when the option `error` names took its value from the
// environment (it is set and the option is not on the command line `argv`); else "".
std::string EnvironmentSource(const CLI::App& app, const CLI::ParseError& error, int argc,
                              const char* const* argv);

}  // namespace taxirl::cli
