#include "learner/tabular/policy_csv.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <fstream>
#include <optional>
#include <sstream>
#include <string_view>

#include "common/files/file_system.h"
#include "common/game/taxi_world.h"

namespace taxirl {
namespace {

// The comma-separated fields of a line, blanks and a trailing CR trimmed.
std::vector<std::string> SplitFields(const std::string& text) {
  std::vector<std::string> fields;
  std::stringstream stream(text);
  std::string field;
  while (std::getline(stream, field, ',')) {
    while (!field.empty() && (field.back() == '\r' || field.back() == ' ')) field.pop_back();
    while (!field.empty() && field.front() == ' ') field.erase(0, 1);
    fields.push_back(field);
  }
  return fields;
}

bool ParseInt(const std::string& text, int* value) {
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return error == std::errc() && end == text.data() + text.size();
}

// Shortest text that reads back as the same double.
std::string_view FormatShortest(double value, char (&buffer)[32]) {
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string_view(buffer, end - buffer);
}

void WriteStateFields(std::ostream& out, int s) {
  const TaxiState t = DecodeState(s);
  out << s << ',' << t.row << ',' << t.col << ',' << t.passenger << ',' << t.destination << ','
      << t.delivered;
}

}  // namespace

Result<std::vector<int>> ReadPolicyCsv(const std::string& path, int num_states) {
  Result<PolicyTable> table = ReadPolicyTable(path, num_states);
  if (!table.ok()) return table.status();
  return std::move(table->actions);
}

Result<GamePolicyTable> ReadGamePolicyTable(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::InvalidArgument("required a readable CSV file, got " + path);
  std::string line;
  int rows = 0;
  while (std::getline(in, line)) {
    rows += !line.empty() && line != "\r" && std::isdigit(static_cast<unsigned char>(line[0]));
  }
  const int classic = NumStates(Game::kClassic), three = NumStates(Game::kThreePassengers);
  if (rows != classic && rows != three) {
    return Status::InvalidArgument(path + ": required one row per state of a game (" +
                                   std::to_string(classic) + ": classic, " + std::to_string(three) +
                                   ": three), got " + std::to_string(rows));
  }
  GamePolicyTable policy;
  policy.game = rows == classic ? Game::kClassic : Game::kThreePassengers;
  Result<PolicyTable> table = ReadPolicyTable(path, rows);
  if (!table.ok()) return table.status();
  policy.table = std::move(*table);
  return policy;
}

Result<PolicyTable> ReadPolicyTable(const std::string& path, int num_states) {
  std::ifstream in(path);
  if (!in) return Status::InvalidArgument("required a readable CSV file, got " + path);
  std::vector<int> actions(num_states, -1);
  std::vector<double> values;
  std::optional<size_t> value_column;
  std::string line;
  int line_number = 0;
  size_t state_column = 0;
  size_t action_column = 1;
  const auto bad = [&](const std::string& what) {
    return Status::InvalidArgument(path + ", line " + std::to_string(line_number) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line == "\r") continue;
    const std::vector<std::string> fields = SplitFields(line);
    if (line_number == 1 && !fields.empty() && !fields[0].empty() &&
        !std::isdigit(static_cast<unsigned char>(fields[0][0]))) {
      std::optional<size_t> found_state, found_action;
      for (size_t i = 0; i < fields.size(); ++i) {
        if (fields[i] == "state") found_state = i;
        if (fields[i] == "action") found_action = i;
        if (fields[i] == "value") value_column = i;
      }
      if (!found_state || !found_action) {
        return bad("required a header with columns state and action, got '" + line + "'");
      }
      state_column = *found_state;
      action_column = *found_action;
      if (value_column) values.assign(num_states, 0.0);
      continue;
    }
    if (fields.size() <= std::max(state_column, action_column)) {
      return bad("required state,action, got '" + line + "'");
    }
    int state = 0;
    int action = 0;
    if (!ParseInt(fields[state_column], &state) || state < 0 || state >= num_states) {
      return bad("required a state in [0, " + std::to_string(num_states) + "), got '" +
                 fields[state_column] + "'");
    }
    if (!ParseInt(fields[action_column], &action) || action < 0 || action >= kNumActions) {
      return bad("required an action in [0, 5], got '" + fields[action_column] + "'");
    }
    if (actions[state] != -1) return bad("state " + std::to_string(state) + " given twice");
    actions[state] = action;
    if (value_column) {
      const std::string& text = *value_column < fields.size() ? fields[*value_column] : "";
      const auto [end, error] =
          std::from_chars(text.data(), text.data() + text.size(), values[state]);
      if (text.empty() || error != std::errc() || end != text.data() + text.size()) {
        return bad("required a number in column value, got '" + text + "'");
      }
    }
  }
  const auto given = std::count_if(actions.begin(), actions.end(), [](int a) { return a != -1; });
  if (given != num_states) {
    return Status::InvalidArgument(path + ": required an action for each of the " +
                                   std::to_string(num_states) + " states, got " +
                                   std::to_string(given));
  }
  return PolicyTable{std::move(actions), std::move(values)};
}

namespace {

// Writes `text` to `path` whole and durably, through the FileSystem seam.
Status WriteCsv(const std::string& path, const std::string& text) {
  if (Status status = WriteFileAtomically(PosixFileSystem(), path, text, FileAccess::kShared);
      !status.ok()) {
    return Status::IoError("required a writable file, got " + path + " (" + status.message() + ")");
  }
  return Status::Ok();
}

}  // namespace

Status WriteStateTableCsv(const std::string& path, std::span<const double> values,
                          std::span<const int> policy) {
  std::ostringstream out;
  out << kStateTableHeader << '\n';
  char buffer[32];
  for (size_t s = 0; s < values.size(); ++s) {
    WriteStateFields(out, static_cast<int>(s));
    out << ',' << FormatShortest(values[s], buffer) << ',' << policy[s] << '\n';
  }
  return WriteCsv(path, out.str());
}

Status WriteQTableCsv(const std::string& path, std::span<const double> q) {
  std::ostringstream out;
  out << kQTableHeader << '\n';
  char buffer[32];
  const size_t states = q.size() / kNumActions;
  for (size_t s = 0; s < states; ++s) {
    WriteStateFields(out, static_cast<int>(s));
    for (int a = 0; a < kNumActions; ++a)
      out << ',' << FormatShortest(q[s * kNumActions + a], buffer);
    out << '\n';
  }
  return WriteCsv(path, out.str());
}

}  // namespace taxirl
