// Command-line conventions shared by `taxi`, `taxi-learner` and `taxi-worker`.
//
// Every option reads, in increasing priority, its default, a config file (`--config FILE`,
// `key = value` lines named as the long option), the environment variable
// TAXIRL_<OPTION> (upper case, '-' as '_') and the command line. The effective options are
// printed to stderr at start unless --quiet. A bad option exits with status 2 and a message
// that names the option and what it accepts.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/base/status.h"
#include "common/game/taxi_world.h"

namespace taxirl::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 2;

// The exit status of a failed `status`: kExitUsage when what the user asked for is refused
// (InvalidArgument, FailedPrecondition: a bad value, a file in the way), kExitFailure when
// the system or the run failed (IoError and the rest).
int ExitStatusOf(const Status& status);

// Adds --config, --quiet, --print-config and --help, and the help's layout: options under
// their group's heading, values shown short ("--gamma X (default 0.99)", "--game
// {classic,three}"), and a footer on the config file and the TAXIRL_* variables. Call first.
void AddStandardOptions(CLI::App* app, bool* quiet);

// --game classic|three, --rainy P, --step-reward, --delivery-reward, --illegal-reward,
// --time-limit, under the heading kGameGroup.
void AddGameOptions(CLI::App* app, GameConfig* config);

// The headings --help lists options under, in this order after the standard options.
inline constexpr char kGameGroup[] = "Game";
inline constexpr char kNetworkGroup[] = "Network";
inline constexpr char kLearningRuleGroup[] = "Learning rule";
inline constexpr char kRunGroup[] = "Run";
inline constexpr char kServiceGroup[] = "Service";
inline constexpr char kOutputGroup[] = "Output";

// While it lives, the options added to `app` are listed under `group` in --help; then the
// heading in use before it applies again. Scopes nest.
class HelpGroup {
 public:
  HelpGroup(CLI::App* app, const std::string& group);
  ~HelpGroup();
  HelpGroup(const HelpGroup&) = delete;
  HelpGroup& operator=(const HelpGroup&) = delete;

 private:
  CLI::App* app_;
  std::string previous_;
};

// A transform that accepts one of `names` in any case and passes it on as written in
// `names` ("Classic" -> "classic"); anything else is "required one of classic, three, got
// 'four'", with "(did you mean 'three'?)" when a name is near. Its help text is the set.
CLI::Validator ChoiceOf(std::vector<std::string> names);

// Adds an option that takes one of `choices` by name (ChoiceOf: in any case), stores the
// matching value and shows the current value's name as its default.
template <typename T>
CLI::Option* AddChoiceOption(CLI::App* app, const std::string& name,
                             const std::vector<std::pair<std::string, T>>& choices, T* value,
                             const std::string& description) {
  std::vector<std::string> names;
  std::string default_name;
  for (const auto& [choice_name, choice] : choices) {
    names.push_back(choice_name);
    if (choice == *value) default_name = choice_name;
  }
  return app
      ->add_option_function<std::string>(
          name,
          [choices, value](const std::string& given) {
            for (const auto& [choice_name, choice] : choices) {
              if (choice_name == given) *value = choice;
            }
          },
          description)
      ->transform(ChoiceOf(std::move(names)))
      ->default_str(default_name);
}

// Parses argv after binding every long option to its TAXIRL_* variable. Returns an exit
// status when the program should stop now (help printed: 0; bad usage: 2), else nullopt.
// Before CLI11 reads them, the --config file is checked line by line (common/
// config_file.h: an unknown key or a malformed line is a usage error naming file and
// line) and the environment is checked: an unknown TAXIRL_* variable is a warning on
// stderr, a list option's variable with an empty item (TAXIRL_HIDDEN=,,) an error. Every
// value, from any source and positional ones too, must be UTF-8 text: one that is not is a
// usage error naming the option and showing the value escaped ('runs/bad\xFF').
std::optional<int> Parse(CLI::App* app, int argc, const char* const* argv);

// `message` with every run of more than 20 digits written as "the largest number": no
// 309-digit DBL_MAX in an error message.
std::string ShortenHugeNumbers(const std::string& message);

// The `--config` file format: one `option = value` per line, as --print-config prints it.
std::string EffectiveOptions(const CLI::App& app);
// One line: the options given (by config file, environment or command line) and how many
// there are: "taxi train: --game=classic --seed=3 (--print-config lists all 45)".
std::string OptionsSummary(const CLI::App& app);
// Prints OptionsSummary() to stderr unless quiet.
void PrintEffectiveOptions(const CLI::App& app, bool quiet);

}  // namespace taxirl::cli
