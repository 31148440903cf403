// The commands of the `taxi` front door (SPEC 7). Each takes the arguments after the
// command name (argv[0] is "taxi <command>") and returns the process exit status:
// 0 success, 2 bad usage, 1 any other failure.
#pragma once

namespace taxirl::commands {

int Play(int argc, const char* const* argv);
int Model(int argc, const char* const* argv);
int Solve(int argc, const char* const* argv);
int Train(int argc, const char* const* argv);
int Eval(int argc, const char* const* argv);
int Watch(int argc, const char* const* argv);
int LearnerStatus(int argc, const char* const* argv);
int Keygen(int argc, const char* const* argv);
int Plot(int argc, const char* const* argv);
int Sweep(int argc, const char* const* argv);

}  // namespace taxirl::commands
