#include "common/cli.h"

#include <cctype>
#include <cstdlib>
#include <iostream>
#include <map>

#include "common/format.h"

namespace taxirl::cli {

void AddStandardOptions(CLI::App* app, bool* quiet) {
  app->set_config("--config", "", "Read options from FILE: one `option = value` per line");
  app->add_flag("--quiet", *quiet, "Do not print the options summary at start");
  // Read back by its count in Parse(); not a config key itself.
  app->add_flag_callback(
         "--print-config", [] {}, "Print every effective option in the --config format and exit")
      ->configurable(false);
  app->set_help_flag("-h,--help", "Print this help and exit");
}

void AddGameOptions(CLI::App* app, GameConfig* config) {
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
         "0.8); off by default")
      ->check(CLI::IsMember({"off"}) | CLI::Range(0.0, 1.0))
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

std::string EnvironmentName(const std::string& long_option) {
  std::string name = "TAXIRL_";
  for (char c : long_option) {
    name += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  return name;
}

namespace {

void BindEnvironment(CLI::App* app) {
  for (CLI::Option* option : app->get_options()) {
    if (option->get_lnames().empty() || option == app->get_help_ptr() ||
        option == app->get_config_ptr()) {
      continue;
    }
    option->envname(EnvironmentName(option->get_lnames().front()));
  }
}

// " (from TAXIRL_GAME=bogus)" when the option the error names took its value from the
// environment: in a container that variable, not a flag, is what the user must fix.
std::string EnvironmentSource(const CLI::App& app, const CLI::ParseError& error, int argc,
                              const char* const* argv) {
  const std::string message = error.what();
  auto on_command_line = [&](const std::string& flag) {
    for (int i = 1; i < argc; ++i) {
      const std::string_view arg = argv[i];
      if (arg == flag || arg.rfind(flag + "=", 0) == 0) return true;
    }
    return false;
  };
  for (const CLI::Option* option : app.get_options()) {
    const std::string& variable = option->get_envname();
    if (variable.empty() || option->get_lnames().empty()) continue;
    const char* value = std::getenv(variable.c_str());
    const std::string flag = "--" + option->get_lnames().front();
    if (value != nullptr && message.rfind(flag + ":", 0) == 0 && !on_command_line(flag)) {
      return " (from " + variable + "=" + value + ")";
    }
  }
  return "";
}

}  // namespace

std::optional<int> Parse(CLI::App* app, int argc, const char* const* argv) {
  BindEnvironment(app);
  try {
    app->parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app->help();
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app->help("", CLI::AppFormatMode::All);
    return kExitOk;
  } catch (const CLI::ParseError& error) {
    std::cerr << app->get_name() << ": error: " << error.what()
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
