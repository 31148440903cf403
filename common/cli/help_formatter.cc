#include "common/cli/help_formatter.h"

#include <string>
#include <vector>

namespace taxirl::cli {
namespace {

// --help as people read it: each option with a short value name ("--gamma X", "--game
// {classic,three}", "--time-limit N in [1, 1000000]") instead of CLI11's type names and
// per-option environment names, the default and any exclusion after the description, and
// descriptions wrapped beside the names.
class HelpFormatter : public CLI::Formatter {
 public:
  std::string make_option(const CLI::Option* option, bool is_positional) const override {
    std::string notes;
    if (!option->get_default_str().empty() && option->get_type_size() != 0) {
      notes = "default " + option->get_default_str();
    }
    for (const CLI::Option* other : option->get_excludes()) {
      notes += (notes.empty() ? "not with " : "; not with ") + other->get_name();
    }
    std::string description = make_option_desc(option);
    if (option->get_required()) description = "Required. " + description;
    if (!notes.empty()) description += " (" + notes + ")";
    return Wrapped("  " + make_option_name(option, is_positional) + make_option_opts(option),
                   kNameColumn, description);
  }

  // As CLI11's, with one blank line between groups (CLI11 puts two); no subcommands here.
  std::string make_help(const CLI::App* app, std::string name,
                        CLI::AppFormatMode mode) const override {
    return make_description(app) + make_usage(app, name) + make_positionals(app) +
           Groups(app, mode) + "\n" + make_footer(app);
  }

  std::string Groups(const CLI::App* app, CLI::AppFormatMode mode) const {
    std::string out;
    for (const std::string& group : app->get_groups()) {
      const std::vector<const CLI::Option*> options =
          app->get_options([&](const CLI::Option* option) {
            return option->get_group() == group && option->nonpositional() &&
                   (mode != CLI::AppFormatMode::Sub ||
                    (option != app->get_help_ptr() && option != app->get_help_all_ptr()));
          });
      if (!group.empty() && !options.empty()) out += make_group(group, false, options);
    }
    return out;
  }

  std::string make_footer(const CLI::App* app) const override {
    return app->get_footer().empty() ? "" : Wrapped("", 0, app->get_footer());
  }

  std::string make_option_opts(const CLI::Option* option) const override {
    if (!option->get_option_text().empty()) return " " + option->get_option_text();
    if (option->get_type_size() == 0) return "";
    std::string value = " " + ValueName(option->get_type_name());
    if (option->get_expected_max() == CLI::detail::expected_max_vector_size) value += ",...";
    return value;
  }

 private:
  static constexpr size_t kNameColumn = 34;
  static constexpr size_t kWidth = 100;

  // CLI11's "FLOAT:FLOAT in [0 - 1]" as "X in [0, 1]"; a set of choices as itself; a
  // type name an option set itself ("P|off") as is.
  static std::string ValueName(const std::string& type_name) {
    const size_t colon = type_name.find(':');
    const std::string type = type_name.substr(0, colon);
    const std::string checks = colon == std::string::npos ? "" : type_name.substr(colon + 1);
    std::string name;
    if (type == "INT" || type == "UINT") {
      name = "N";
    } else if (type == "FLOAT") {
      name = "X";
    } else if (type == "TEXT") {
      name = "VALUE";
    } else {
      return type;
    }
    if (!checks.empty() && checks.front() == '{') return checks;
    if (const size_t range = checks.find(" in ["); range != std::string::npos) {
      std::string bounds = checks.substr(range);
      if (const size_t dash = bounds.find(" - "); dash != std::string::npos) {
        bounds.replace(dash, 3, ", ");
      }
      return name + bounds;
    }
    if (checks == "POSITIVE") return name + " > 0";
    if (checks == "NONNEGATIVE") return name + " >= 0";
    return name;
  }

  // `left`, then `text` from column `indent` on, wrapped at kWidth.
  static std::string Wrapped(const std::string& left, size_t indent, const std::string& text) {
    std::string out = left;
    size_t column = left.size();
    if (column > 0 && column + 1 > indent) {
      out += "\n";
      column = 0;
    }
    out += std::string(indent - column, ' ');
    column = indent;
    size_t start = 0;
    while (start < text.size()) {
      size_t end = text.find(' ', start);
      if (end == std::string::npos) end = text.size();
      const std::string word = text.substr(start, end - start);
      if (column > indent && column + 1 + word.size() > kWidth) {
        out += "\n" + std::string(indent, ' ');
        column = indent;
      } else if (column > indent) {
        out += ' ';
        ++column;
      }
      out += word;
      column += word.size();
      start = end + 1;
    }
    return out + "\n";
  }
};

}  // namespace

std::shared_ptr<CLI::Formatter> MakeHelpFormatter() { return std::make_shared<HelpFormatter>(); }

}  // namespace taxirl::cli
