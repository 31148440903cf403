#include "common/base/text.h"

#include <cstdint>
#include <cstdio>

namespace taxirl {

bool IsValidUtf8(std::string_view text) {
  size_t i = 0;
  while (i < text.size()) {
    const auto lead = static_cast<uint8_t>(text[i]);
    if (lead < 0x80) {
      ++i;
      continue;
    }
    // The sequence's length and the range its second byte must lie in (RFC 3629 section 4):
    // the narrow ranges after E0, ED, F0 and F4 exclude overlong forms, surrogates and
    // code points above U+10FFFF.
    size_t length = 0;
    uint8_t second_low = 0x80, second_high = 0xBF;
    if (lead >= 0xC2 && lead <= 0xDF) {
      length = 2;
    } else if (lead >= 0xE0 && lead <= 0xEF) {
      length = 3;
      if (lead == 0xE0) second_low = 0xA0;
      if (lead == 0xED) second_high = 0x9F;
    } else if (lead >= 0xF0 && lead <= 0xF4) {
      length = 4;
      if (lead == 0xF0) second_low = 0x90;
      if (lead == 0xF4) second_high = 0x8F;
    } else {
      return false;  // a continuation byte, C0, C1 or F5 to FF cannot start a character
    }
    if (text.size() - i < length) return false;
    const auto second = static_cast<uint8_t>(text[i + 1]);
    if (second < second_low || second > second_high) return false;
    for (size_t k = 2; k < length; ++k) {
      const auto next = static_cast<uint8_t>(text[i + k]);
      if (next < 0x80 || next > 0xBF) return false;
    }
    i += length;
  }
  return true;
}

std::string PrintableExcerpt(std::string_view text, size_t limit) {
  std::string out;
  size_t used = 0;
  for (; used < text.size() && out.size() < limit; ++used) {
    const char c = text[used];
    if (c >= 0x20 && c < 0x7F) {
      out += c;
    } else {
      char escaped[5];
      std::snprintf(escaped, sizeof escaped, "\\x%02X", static_cast<unsigned char>(c));
      out += escaped;
    }
  }
  if (used < text.size()) out += "...";
  return out;
}

}  // namespace taxirl
