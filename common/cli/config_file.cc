#include "common/cli/config_file.h"

#include <algorithm>
#include <vector>

#include "common/base/text.h"
#include "common/cli/suggest.h"
#include "common/files/file_system.h"

namespace taxirl {
namespace {

std::string_view Trim(std::string_view text) {
  const size_t first = text.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const size_t last = text.find_last_not_of(" \t\r");
  return text.substr(first, last - first + 1);
}

bool IsKeyCharacter(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
         c == '_';
}

std::string Suggestion(std::string_view key, const std::set<std::string>& known_options) {
  const std::vector<std::string> known(known_options.begin(), known_options.end());
  const std::string best = ClosestName(key, known);
  return best.empty() ? "" : " (did you mean '" + best + "'?)";
}

}  // namespace

Status CheckConfigText(std::string_view text, const std::string& origin,
                       const std::set<std::string>& known_options) {
  int line_number = 0;
  size_t start = 0;
  while (start < text.size()) {
    ++line_number;
    const size_t end = std::min(text.find('\n', start), text.size());
    const std::string_view raw = text.substr(start, end - start);
    start = end + 1;
    const std::string where = origin + " line " + std::to_string(line_number) + ": ";
    for (char c : raw) {
      const auto byte = static_cast<unsigned char>(c);
      if ((byte < 0x20 && c != '\t' && c != '\r') || byte == 0x7F) {
        return Status::InvalidArgument(where + "required text, got a control byte in '" +
                                       PrintableExcerpt(raw) + "'");
      }
    }
    const std::string_view line = Trim(raw);
    if (line.empty() || line[0] == '#' || line[0] == ';') continue;
    if (line.front() == '[') {
      if (line == "[default]") continue;
      return Status::InvalidArgument(where + "required `option = value`, got the section '" +
                                     PrintableExcerpt(line) + "' (config files have none)");
    }
    const size_t equals = line.find('=');
    if (equals == std::string_view::npos) {
      return Status::InvalidArgument(where + "required `option = value`, got '" +
                                     PrintableExcerpt(line) + "'");
    }
    const std::string_view key = Trim(line.substr(0, equals));
    if (key.empty() || !std::all_of(key.begin(), key.end(), IsKeyCharacter)) {
      return Status::InvalidArgument(where + "required an option name before '=', got '" +
                                     PrintableExcerpt(key) + "'");
    }
    if (!known_options.contains(std::string(key))) {
      return Status::InvalidArgument(where + "unknown option '" + PrintableExcerpt(key) + "'" +
                                     Suggestion(key, known_options));
    }
    const std::string_view value = Trim(line.substr(equals + 1));
    if (!IsValidUtf8(value)) {
      return Status::InvalidArgument(where + "--" + std::string(key) +
                                     ": required UTF-8 text, got '" + PrintableExcerpt(value) +
                                     "'");
    }
  }
  return Status::Ok();
}

Result<std::string> ReadConfigFile(const std::string& path) {
  Result<std::string> text = PosixFileSystem().ReadRegularFile(path, kMaxConfigFileBytes);
  if (!text.ok()) return Status::InvalidArgument("--config: " + text.status().message());
  return text;
}

}  // namespace taxirl
