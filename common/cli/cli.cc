#include "common/cli/cli.h"

#include <algorithm>
#include <cctype>
#include <iostream>
#include <set>
#include <string_view>

#include "common/base/format.h"
#include "common/base/text.h"
#include "common/cli/cli_environment.h"
#include "common/cli/config_file.h"
#include "common/cli/help_formatter.h"
#include "common/cli/suggest.h"

namespace taxirl::cli {

namespace {

std::string Joined(const std::vector<std::string>& names, const std::string& separator) {
  std::string out;
  for (const std::string& name : names) out += (out.empty() ? "" : separator) + name;
  return out;
}

bool EqualIgnoringCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

}  // namespace

HelpGroup::HelpGroup(CLI::App* app, const std::string& group)
    : app_(app), previous_(app->option_defaults()->get_group()) {
  app_->option_defaults()->group(group);
}

HelpGroup::~HelpGroup() { app_->option_defaults()->group(previous_); }

CLI::Validator ChoiceOf(std::vector<std::string> names) {
  const std::string set = "{" + Joined(names, ",") + "}";
  return CLI::Validator(
      [names = std::move(names)](std::string& given) -> std::string {
        for (const std::string& name : names) {
          if (EqualIgnoringCase(given, name)) {
            given = name;
            return "";
          }
        }
        const std::string near = ClosestName(given, names);
        return "required one of " + Joined(names, ", ") + ", got '" + PrintableExcerpt(given) +
               "'" + (near.empty() ? "" : " (did you mean '" + near + "'?)");
      },
      set);
}

int ExitStatusOf(const Status& status) {
  const Status::Code code = status.code();
  return code == Status::Code::kInvalidArgument || code == Status::Code::kFailedPrecondition
             ? kExitUsage
             : kExitFailure;
}

void AddStandardOptions(CLI::App* app, bool* quiet) {
  app->formatter(MakeHelpFormatter());
  app->footer(
      "Every option can also be given in a --config file (one `option = value` per line, as "
      "--print-config prints them) or as an environment variable TAXIRL_<OPTION> (upper case, "
      "- as _: TAXIRL_MAX_STEPS=100000). Choices may be written in any case.");
  app->set_config("--config", "", "Read options from FILE: one `option = value` per line")
      ->type_name("FILE");
  app->add_flag("--quiet", *quiet, "Do not print the options summary at start");
  // Read back by its count in Parse(); not a config key itself.
  app->add_flag_callback(
         "--print-config", [] {}, "Print every effective option in the --config format and exit")
      ->configurable(false);
  app->set_help_flag("-h,--help", "Print this help and exit");
}

void AddGameOptions(CLI::App* app, GameConfig* config) {
  const HelpGroup group(app, kGameGroup);
  // Enumerations are parsed from their names, so the effective options print names and
  // can be read back as a config file.
  AddChoiceOption(app, "--game", {{"classic", Game::kClassic}, {"three", Game::kThreePassengers}},
                  &config->game,
                  "classic (one passenger, as Taxi-v3) or three (three passengers per game)");
  app->add_option_function<std::string>(
         "--rainy",
         [config](const std::string& value) {
           config->move_success_probability = value == "off" ? 1.0 : std::stod(value);
         },
         "Rainy roads: a move goes the intended way with probability P (Gymnasium's is "
         "0.8)")
      ->transform(ChoiceOf({"off"}) | CLI::Range(0.0, 1.0))
      ->type_name("P|off")
      ->default_str(config->rainy() ? ShortNumber(config->move_success_probability) : "off");
  app->add_option("--step-reward", config->rewards.step, "Reward of every ordinary step")
      ->capture_default_str();
  app->add_option("--delivery-reward", config->rewards.delivery, "Reward of a delivery")
      ->capture_default_str();
  app->add_option("--illegal-reward", config->rewards.illegal,
                  "Reward of a pickup or dropoff that is not allowed")
      ->capture_default_str();
  app->add_option("--time-limit", config->time_limit, "Steps after which an episode is truncated")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
}

namespace {

// " (did you mean --gamma?)" for the first long option on the command line that `app`
// does not have, when one of its options is near; CLI11 only says it was not expected.
std::string UnknownOptionSuggestion(const CLI::App& app, int argc, const char* const* argv) {
  std::vector<std::string> known;
  for (const CLI::Option* option : app.get_options()) {
    for (const std::string& name : option->get_lnames()) known.push_back("--" + name);
  }
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--") break;
    if (arg.rfind("--", 0) != 0) continue;
    const std::string flag(arg.substr(0, arg.find('=')));
    if (std::find(known.begin(), known.end(), flag) != known.end()) continue;
    const std::string near = ClosestName(flag, known);
    if (!near.empty()) return " (did you mean " + near + "?)";
  }
  return "";
}

// The file named by --config FILE or --config=FILE on the command line, if any.
std::optional<std::string> ConfigPath(int argc, const char* const* argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--") break;
    if (arg == "--config" && i + 1 < argc) return std::string(argv[i + 1]);
    if (arg.rfind("--config=", 0) == 0) return std::string(arg.substr(9));
  }
  return std::nullopt;
}

// CLI11 silently skips config lines it does not know; SPEC 7 makes them errors.
Status CheckConfigFile(const CLI::App& app, int argc, const char* const* argv) {
  const std::optional<std::string> path = ConfigPath(argc, argv);
  if (!path) return Status::Ok();
  if (!IsValidUtf8(*path)) {
    return Status::InvalidArgument("--config: required UTF-8 text, got '" +
                                   PrintableExcerpt(*path, kWholeText) + "'");
  }
  Result<std::string> text = ReadConfigFile(*path);
  if (!text.ok()) return text.status();
  std::set<std::string> known;
  for (const CLI::Option* option : app.get_options()) {
    if (option == app.get_help_ptr() || option == app.get_config_ptr()) continue;
    for (const std::string& name : option->get_lnames()) known.insert(name);
  }
  return CheckConfigText(*text, "config file '" + *path + "'", known);
}

// Option values reach JSON (the metrics header, report.json, the pages), which requires
// UTF-8: a value that is not is a usage error naming the option, whichever source gave it.
// A transform runs before the option's other validators, so none of them sees the bytes.
void RequireUtf8Values(CLI::App* app) {
  const CLI::Validator utf8(
      [](const std::string& value) -> std::string {
        if (IsValidUtf8(value)) return "";
        return "required UTF-8 text, got '" + PrintableExcerpt(value, kWholeText) + "'";
      },
      "");
  for (CLI::Option* option : app->get_options()) option->transform(utf8);
}

}  // namespace

std::string ShortenHugeNumbers(const std::string& message) {
  // CLI11's PositiveNumber and NonNegativeNumber print DBL_MAX with all its 309 digits.
  constexpr size_t kLongest = 20;
  std::string out;
  size_t i = 0;
  while (i < message.size()) {
    size_t end = i;
    while (end < message.size() &&
           (std::isdigit(static_cast<unsigned char>(message[end])) || message[end] == '.')) {
      ++end;
    }
    if (end == i) {
      out += message[i++];
      continue;
    }
    out += end - i > kLongest ? std::string("the largest number") : message.substr(i, end - i);
    i = end;
  }
  return out;
}

std::optional<int> Parse(CLI::App* app, int argc, const char* const* argv) {
  RequireUtf8Values(app);
  BindEnvironment(app);
  for (const Status& status : {CheckConfigFile(*app, argc, argv), CheckEnvironment(*app)}) {
    if (!status.ok()) {
      std::cerr << app->get_name() << ": error: " << status.message() << "\n"
                << "Run '" << app->get_name() << " --help' for the options and what they accept.\n";
      return kExitUsage;
    }
  }
  try {
    app->parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app->help();
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app->help("", CLI::AppFormatMode::All);
    return kExitOk;
  } catch (const CLI::ExtrasError& error) {
    std::cerr << app->get_name() << ": error: " << PrintableExcerpt(error.what(), kWholeText)
              << UnknownOptionSuggestion(*app, argc, argv) << "\n"
              << "Run '" << app->get_name() << " --help' for the options and what they accept.\n";
    return kExitUsage;
  } catch (const CLI::ParseError& error) {
    std::cerr << app->get_name() << ": error: " << ShortenHugeNumbers(error.what())
              << EnvironmentSource(*app, error, argc, argv) << "\n"
              << "Run '" << app->get_name() << " --help' for the options and what they accept.\n";
    return kExitUsage;
  }
  if (const CLI::Option* print = app->get_option_no_throw("--print-config");
      print != nullptr && print->count() > 0) {
    std::cout << EffectiveOptions(*app);
    return kExitOk;
  }
  return std::nullopt;
}

std::string EffectiveOptions(const CLI::App& app) { return app.config_to_str(true, false); }

std::string OptionsSummary(const CLI::App& app) {
  std::string given;
  int count = 0;
  for (const CLI::Option* option : app.get_options()) {
    if (option->get_lnames().empty() || option == app.get_help_ptr() ||
        option == app.get_config_ptr()) {
      continue;
    }
    ++count;
    if (option->count() == 0 || option->get_lnames().front() == "print-config") continue;
    // A flag takes no value; an option shows the one it got.
    const std::string value =
        option->get_type_size_max() == 0 ? "" : "=" + option->as<std::string>();
    given += " --" + option->get_lnames().front() + value;
  }
  return app.get_name() + ":" + (given.empty() ? " default options" : given) +
         " (--print-config lists all " + std::to_string(count) + ")";
}

void PrintEffectiveOptions(const CLI::App& app, bool quiet) {
  if (quiet) return;
  std::cerr << OptionsSummary(app) << "\n";
}

}  // namespace taxirl::cli
