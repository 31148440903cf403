// "Did you mean ...?" for usage errors: the known name nearest a mistyped one.
#pragma once

#include <span>
#include <string>
#include <string_view>

namespace taxirl {

// The name in `known` closest to `given` by edit distance (Levenshtein, ignoring case),
// when it is within two edits; "" otherwise (a guess further off would mislead).
std::string ClosestName(std::string_view given, std::span<const std::string> known);

}  // namespace taxirl
