#include "common/base/json_text.h"

namespace taxirl {

std::string EscapeJsonForScript(std::string_view json_text) {
  // U+2028 and U+2029 in UTF-8; older JavaScript engines end a string literal at them.
  constexpr std::string_view kLineSeparator = "\xE2\x80\xA8";
  constexpr std::string_view kParagraphSeparator = "\xE2\x80\xA9";
  std::string out;
  out.reserve(json_text.size());
  for (size_t i = 0; i < json_text.size(); ++i) {
    const char c = json_text[i];
    if (c == '<') {
      out += "\\u003c";
    } else if (c == '>') {
      out += "\\u003e";
    } else if (c == '&') {
      out += "\\u0026";
    } else if (json_text.substr(i, 3) == kLineSeparator) {
      out += "\\u2028";
      i += 2;
    } else if (json_text.substr(i, 3) == kParagraphSeparator) {
      out += "\\u2029";
      i += 2;
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace taxirl
