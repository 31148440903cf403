// taxi: the front door of taxirl. `taxi <command> --help` tells each command's options.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "common/cli/cli.h"
#include "common/cli/suggest.h"
#include "deploy/cli/commands.h"

namespace {

struct Command {
  const char* name;
  int (*run)(int argc, const char* const* argv);
  const char* summary;
};

const Command kCommands[] = {
    {"play", taxirl::commands::Play, "drive the taxi yourself in the terminal"},
    {"model", taxirl::commands::Model, "print the full model (every outcome of every action)"},
    {"solve", taxirl::commands::Solve, "run a tabular solver or learner, scored exactly"},
    {"train", taxirl::commands::Train,
     "train an a3c, a2c, vpg, impala or ppo agent (--in-process: no sockets)"},
    {"sweep", taxirl::commands::Sweep, "train one in-process run per seed; results table, curves"},
    {"plot", taxirl::commands::Plot, "draw the learning curves of runs (HTML, SVG or PNG)"},
    {"eval", taxirl::commands::Eval, "score a saved model exactly (greedy and stochastic)"},
    {"watch", taxirl::commands::Watch, "show a saved agent driving, step by step"},
    {"status", taxirl::commands::LearnerStatus,
     "ask a running learner for its stats (health check)"},
    {"keygen", taxirl::commands::Keygen, "write a CURVE key pair for learner or worker"},
};

void PrintUsage(std::ostream& out) {
  out << "taxi: reinforcement learning on Taxi World\n\n"
         "Usage: taxi <command> [options]   (taxi <command> --help for its options)\n\n"
         "Commands:\n";
  for (const Command& command : kCommands) {
    out << "  " << command.name << std::string(10 - std::strlen(command.name), ' ')
        << command.summary << "\n";
  }
  out << "\nEvery option can also come from --config FILE or a TAXIRL_<OPTION> variable.\n";
}

}  // namespace

int main(int argc, char** argv) {
  // Logs go to stderr: stdout carries what a command prints (a report, a model, JSON).
  spdlog::set_default_logger(spdlog::stderr_color_mt("taxi"));
  if (argc < 2) {
    PrintUsage(std::cerr);
    return taxirl::cli::kExitUsage;
  }
  const std::string name = argv[1];
  if (name == "-h" || name == "--help" || name == "help") {
    PrintUsage(std::cout);
    return taxirl::cli::kExitOk;
  }
  for (const Command& command : kCommands) {
    if (name == command.name) {
      // The command sees "taxi <command>" as its program name.
      std::string program = std::string("taxi ") + command.name;
      std::vector<const char*> args = {program.c_str()};
      for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
      return command.run(static_cast<int>(args.size()), args.data());
    }
  }
  std::vector<std::string> names;
  for (const Command& command : kCommands) names.emplace_back(command.name);
  const std::string near = taxirl::ClosestName(name, names);
  std::cerr << "taxi: unknown command '" << name << "'"
            << (near.empty() ? "" : " (did you mean '" + near + "'?)") << "\n\n";
  PrintUsage(std::cerr);
  return taxirl::cli::kExitUsage;
}
