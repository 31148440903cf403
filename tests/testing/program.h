// Runs a program to completion for a test: a BackgroundProcess (process.h) waited for, its
// output captured.
//
// Contract of RunProgram(argv, extra_env, deadline):
// - argv[0] is the program's path (not searched in PATH); stdin is /dev/null.
// - The child's environment is the test's without TAXIRL_* variables (so option sources
//   stay under the test's control), plus `extra_env` ("NAME=value").
// - stdout and stderr are captured in files and read once the child has exited; output a
//   still-running grandchild writes later is not waited for.
// - At `deadline` the child is killed with SIGKILL and the test gets a failure; a program
//   that cannot be executed is a failure too.
// - The child is always reaped before returning; exit_code is -1 unless it exited normally.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "tests/testing/process.h"

namespace taxirl::testutil {

constexpr char kTaxiBinary[] = TAXIRL_BINARY_DIR "/deploy/taxi";
constexpr auto kProgramDeadline = std::chrono::seconds(120);

struct ProgramResult {
  int exit_code = -1;  // -1: not started, killed at the deadline or by a signal
  std::string out;
  std::string err;
};

ProgramResult RunProgram(const std::vector<std::string>& argv,
                         const std::vector<std::string>& extra_env = {},
                         std::chrono::seconds deadline = kProgramDeadline);

}  // namespace taxirl::testutil
