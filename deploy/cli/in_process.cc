#include "deploy/cli/in_process.h"

#include <set>
#include <sstream>

#include "common/base/random.h"
#include "common/cli/cli.h"
#include "learner/training/run_folder.h"
#include "worker/rules/experience_actor.h"
#include "worker/rules/learning_rules.h"

namespace taxirl::in_process {
namespace {

// Why each option cannot apply in one process.
const std::vector<std::pair<std::string, std::string>>& DistributedOnly() {
  static const auto* const kOptions = new std::vector<std::pair<std::string, std::string>>{
      {"pushes-in-flight", "an actor's push is applied before it computes the next"},
      {"max-weights-lag", "an actor always acts with the newest weights"},
      {"http", "the dashboard is served by the learner process"},
      {"http-public", "the dashboard is served by the learner process"},
      {"cannot-learn-seconds", "every refused gradient is the run's own, and 200 in a row stop it"},
      {"pin", "there is one process"},
      {"worker-nice", "there are no worker processes"},
  };
  return *kOptions;
}

}  // namespace

std::vector<std::string> DistributedOnlyOptions(const CLI::App& app) {
  std::vector<std::string> names;
  for (const auto& [name, why] : DistributedOnly()) {
    if (app.get_option_no_throw("--" + name) != nullptr) names.push_back(name);
  }
  return names;
}

std::optional<std::string> RefusedOption(const CLI::App& app) {
  for (const auto& [name, why] : DistributedOnly()) {
    const CLI::Option* option = app.get_option_no_throw("--" + name);
    if (option == nullptr || option->count() == 0) continue;
    return "--" + name + ": applies to distributed training only (in one process " + why +
           "); drop it in one process, or train distributed";
  }
  return std::nullopt;
}

std::string RunConfig(const CLI::App& app) {
  const std::vector<std::string> left_out = DistributedOnlyOptions(app);
  const std::set<std::string> leave(left_out.begin(), left_out.end());
  std::istringstream in(RunConfigText(cli::EffectiveOptions(app)));
  std::string line, out;
  while (std::getline(in, line)) {
    if (leave.count(line.substr(0, line.find_first_of(" ="))) > 0) continue;
    out += line + "\n";
  }
  return out;
}

Result<TrainingStats> Train(Trainer* trainer, int workers, const std::atomic<bool>* interrupted) {
  const TrainOptions& options = trainer->options();
  if (LearnsFromExperience(options.algorithm)) {
    std::vector<std::unique_ptr<ExperienceActor>> sources;
    std::vector<ExperienceSource*> actors;
    for (int k = 0; k < workers; ++k) {
      sources.push_back(
          std::make_unique<ExperienceActor>(options, Rng::DeriveSeed(options.seed, k)));
      actors.push_back(sources.back().get());
    }
    return trainer->RunInProcess(std::span<ExperienceSource* const>(actors), interrupted);
  }
  std::vector<std::unique_ptr<LearningRule>> rules;
  std::vector<LearningRule*> actors;
  for (int k = 0; k < workers; ++k) {
    rules.push_back(MakeLearningRule(options, Rng::DeriveSeed(options.seed, k)));
    actors.push_back(rules.back().get());
  }
  return trainer->RunInProcess(std::span<LearningRule* const>(actors), interrupted);
}

}  // namespace taxirl::in_process
