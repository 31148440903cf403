#include "common/cli/suggest.h"

#include <algorithm>
#include <cctype>
#include <vector>

namespace taxirl {
namespace {

char Lower(char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); }

// Levenshtein distance between a and b, case-insensitively.
size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      const size_t substitution = Lower(a[i - 1]) == Lower(b[j - 1]) ? 0 : 1;
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + substitution});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// True when every character of `part` appears in `whole` in order, ignoring case.
bool IsSubsequence(std::string_view part, std::string_view whole) {
  size_t next = 0;
  for (char c : whole) {
    if (next < part.size() && Lower(part[next]) == Lower(c)) ++next;
  }
  return next == part.size();
}

}  // namespace

std::string ClosestName(std::string_view given, std::span<const std::string> known) {
  constexpr size_t kFurthest = 2;
  std::string best;
  size_t best_distance = kFurthest + 1;
  for (const std::string& name : known) {
    if (given.size() > name.size() + kFurthest || name.size() > given.size() + kFurthest) continue;
    const size_t distance = EditDistance(given, name);
    // On a tie, a name that holds every letter typed, in order, is likelier: a letter was
    // left out ("gama": gamma rather than game).
    if (distance < best_distance ||
        (distance == best_distance && IsSubsequence(given, name) && !IsSubsequence(given, best))) {
      best_distance = distance;
      best = name;
    }
  }
  return best;
}

}  // namespace taxirl
