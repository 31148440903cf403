#include "common/cli/cli_environment.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <iostream>
#include <map>
#include <string_view>

#include "common/base/text.h"
#include "common/cli/program_variables.h"

extern char** environ;

namespace taxirl::cli {
namespace {

// The value of list option `option`, read from variable `name`, has no empty item.
Status CheckListItems(const CLI::Option& option, const std::string& name, std::string_view value) {
  std::string_view items = value;
  if (items.size() >= 2 && items.front() == '[' && items.back() == ']') {
    items = items.substr(1, items.size() - 2);
  }
  size_t start = 0;
  while (true) {
    const size_t comma = std::min(items.find(',', start), items.size());
    const std::string_view item = items.substr(start, comma - start);
    if (item.find_first_not_of(" \t") == std::string_view::npos) {
      return Status::InvalidArgument("--" + option.get_lnames().front() +
                                     ": required a comma-separated list without empty items, "
                                     "got '" +
                                     PrintableExcerpt(value) + "' (from " + name + ")");
    }
    if (comma == items.size()) return Status::Ok();
    start = comma + 1;
  }
}

}  // namespace

std::string EnvironmentName(const std::string& long_option) {
  std::string name = "TAXIRL_";
  for (char c : long_option) {
    name += c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  return name;
}

void BindEnvironment(CLI::App* app) {
  for (CLI::Option* option : app->get_options()) {
    if (option->get_lnames().empty() || option == app->get_help_ptr() ||
        option == app->get_config_ptr()) {
      continue;
    }
    option->envname(EnvironmentName(option->get_lnames().front()));
  }
}

Status CheckEnvironment(const CLI::App& app) {
  std::map<std::string, const CLI::Option*> known;
  for (const CLI::Option* option : app.get_options()) {
    if (!option->get_envname().empty()) known[option->get_envname()] = option;
  }
  for (char** entry = environ; entry != nullptr && *entry != nullptr; ++entry) {
    const std::string_view variable = *entry;
    if (variable.rfind("TAXIRL_", 0) != 0) continue;
    const size_t equals = variable.find('=');
    const std::string name(variable.substr(0, equals));
    const std::string_view value =
        equals == std::string_view::npos ? std::string_view() : variable.substr(equals + 1);
    const auto option = known.find(name);
    if (option == known.end()) {
      if (!IsTaxirlVariable(name)) {
        std::cerr << app.get_name() << ": warning: " << PrintableExcerpt(name)
                  << " is not an option of " << app.get_name()
                  << " nor of any taxirl program (ignored)\n";
      }
      continue;
    }
    if (value.empty() || option->second->get_items_expected_max() <= 1) continue;
    if (Status items = CheckListItems(*option->second, name, value); !items.ok()) return items;
  }
  return Status::Ok();
}

std::string EnvironmentSource(const CLI::App& app, const CLI::ParseError& error, int argc,
                              const char* const* argv) {
  // In a container the variable, not a flag, is what the user must fix.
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
      return " (from " + variable + "=" + PrintableExcerpt(value, kWholeText) + ")";
    }
  }
  return "";
}

}  // namespace taxirl::cli
