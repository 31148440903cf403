// Reading the programs' JSON reports in tests, with the library the programs write them
// with (nlohmann-json), instead of a private parser per test file.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace taxirl::testutil {

// The first line of `text` that is a JSON object (a report among log lines); discarded
// (is_discarded()) when there is none.
inline nlohmann::json FirstJsonObject(const std::string& text) {
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.empty() || line[0] != '{') continue;
    nlohmann::json object = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (object.is_object()) return object;
  }
  return nlohmann::json(nlohmann::json::value_t::discarded);
}

// `key`'s value in the first JSON object of `text`: a string as itself, anything else as
// its JSON text ("3", "true", "null"); "" when there is no such key.
inline std::string JsonField(const std::string& text, const std::string& key) {
  const nlohmann::json object = FirstJsonObject(text);
  if (object.is_discarded() || !object.contains(key)) return "";
  const nlohmann::json& value = object[key];
  return value.is_string() ? value.get<std::string>() : value.dump();
}

// `key`'s number; NaN when it is missing or null.
inline double JsonNumber(const std::string& text, const std::string& key) {
  const nlohmann::json object = FirstJsonObject(text);
  if (object.is_discarded() || !object.contains(key) || !object[key].is_number()) return NAN;
  return object[key].get<double>();
}

}  // namespace taxirl::testutil
