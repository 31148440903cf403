#include "deploy/cli/policy_source.h"

namespace taxirl::commands {

void AddPolicySourceOptions(CLI::App* app, PolicySource* source, const std::string& rainy_use) {
  CLI::Option* checkpoint =
      app->add_option("--checkpoint", source->checkpoint, "Checkpoint file written by taxi train");
  CLI::Option* policy = app->add_option("--policy", source->policy,
                                        "Or a tabular policy: the CSV file of taxi solve --out");
  checkpoint->excludes(policy);
  app->add_option("--rainy", source->rainy,
                  rainy_use +
                      " in this rain (probability that a move goes as intended; 1: dry) "
                      "instead of the game's own")
      ->check(CLI::Range(0.0, 1.0));
}

std::string PolicySourceError(const PolicySource& source) {
  if (source.checkpoint.empty() != source.policy.empty()) return "";
  return "--checkpoint, --policy: required one of them";
}

}  // namespace taxirl::commands
