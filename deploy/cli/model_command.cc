// taxi model: prints the full model of a game, for use in other tools.
#include <iostream>

#include "common/cli/cli.h"
#include "common/game/tabular_model.h"
#include "deploy/cli/commands.h"

namespace taxirl::commands {

int Model(int argc, const char* const* argv) {
  CLI::App app("Print the full model: every outcome of every (state, action).", argv[0]);
  bool quiet = false;
  GameConfig game;
  ModelFormat format = ModelFormat::kCsv;
  cli::AddStandardOptions(&app, &quiet);
  cli::AddGameOptions(&app, &game);
  cli::AddChoiceOption(&app, "--format", {{"csv", ModelFormat::kCsv}, {"json", ModelFormat::kJson}},
                       &format,
                       "csv: header state,action,probability,next_state,reward,terminal; "
                       "json: one object with a transitions array");
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  if (Status status = game.Validate(); !status.ok()) {
    std::cerr << argv[0] << ": error: " << status.message() << "\n";
    return cli::kExitUsage;
  }
  cli::PrintEffectiveOptions(app, quiet);

  const TabularModel model = TabularModel::Build(game);
  std::ios::sync_with_stdio(false);
  WriteModel(model, format, std::cout);
  std::cout.flush();
  return std::cout ? cli::kExitOk : cli::kExitFailure;
}

}  // namespace taxirl::commands
