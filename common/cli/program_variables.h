// The TAXIRL_* variables of every taxirl program, in one list: the options of taxi (every
// command), taxi-learner and taxi-worker, and the variables of the build and test scripts.
//
// A container sets one environment for all its programs: the learner's TAXIRL_BIND,
// TAXIRL_MAX_WORKERS, ... are inherited by its health check, `taxi status`, which has no
// such options. cli::Parse (common/cli/cli.h) warns only about a TAXIRL_* variable that no
// program reads (a typo would otherwise change nothing, silently), not about another
// program's. tests/deploy/program_variables_test.cc checks the list against every
// program's --print-config both ways: no option is missing, no name is left over.
#pragma once

#include <span>
#include <string_view>

namespace taxirl {

// The long option names ("max-steps"), sorted; the variable is TAXIRL_MAX_STEPS.
std::span<const std::string_view> ProgramOptionNames();

// True for "TAXIRL_MAX_STEPS" when some program has --max-steps, and for the build and
// test scripts' variables (TAXIRL_NATIVE, TAXIRL_IMAGE, ...).
bool IsTaxirlVariable(std::string_view variable);

}  // namespace taxirl
