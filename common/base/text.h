// Text that comes from outside (an option's value, a file name, a peer's worker id) is
// bytes: it may not be UTF-8, which JSON requires, and it may hold control bytes, which a
// terminal obeys. IsValidUtf8 says whether it may go where UTF-8 is required;
// PrintableExcerpt shows any of it in a message as plain ASCII. Pure, reentrant functions.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace taxirl {

// True when `text` is well-formed UTF-8 (RFC 3629): no stray continuation byte, no
// truncated sequence, no overlong form, no surrogate (U+D800 to U+DFFF), nothing above
// U+10FFFF. The empty text is valid.
bool IsValidUtf8(std::string_view text);

// `text` with every byte outside printable ASCII (0x20 to 0x7E) written as \xNN, cut after
// about `limit` characters of output ("..." marks the cut), for messages: "runs/bad\xFF".
std::string PrintableExcerpt(std::string_view text, size_t limit = 60);

// No cut: a file name in an error message is shown whole.
inline constexpr size_t kWholeText = std::string_view::npos;

}  // namespace taxirl
