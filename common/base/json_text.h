// JSON as text, the one way the project writes it. Strings in JSON come from outside (an
// option's value, a file name, a peer's worker id) and nlohmann's plain dump() throws on
// one that is not UTF-8; JsonText replaces such bytes with U+FFFD instead, so that writing
// a report, a metrics line or a page can never abort a program. ScriptJsonText is the form
// an HTML page embeds in a <script> element. Reentrant functions.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace taxirl {

// `json` as text, compact (indent -1) or indented by `indent` spaces; invalid UTF-8 in a
// string is written as U+FFFD. For nlohmann::json and nlohmann::ordered_json.
template <typename Json>
std::string JsonText(const Json& json, int indent = -1) {
  return json.dump(indent, ' ', false, Json::error_handler_t::replace);
}

// JSON text (JsonText's output) with '<', '>', '&', U+2028 and U+2029 written as \u
// escapes. Outside strings JSON text has none of them, and inside a string the escape
// means the same character, so the result parses to the same value; and no "</script",
// "<!--" or "<script" can appear in it, so inside <script> the HTML parser sees neither
// the end of the element nor a comment that would hide the rest of the page.
std::string EscapeJsonForScript(std::string_view json_text);

// JsonText(json) ready to embed in a <script> element.
template <typename Json>
std::string ScriptJsonText(const Json& json) {
  return EscapeJsonForScript(JsonText(json));
}

}  // namespace taxirl
