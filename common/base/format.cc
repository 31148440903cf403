#include "common/base/format.h"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace taxirl {
namespace {

template <typename Number>
std::string Shortest(Number value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[32];
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof buffer, value);
  return error == std::errc() ? std::string(buffer, end) : std::to_string(value);
}

}  // namespace

std::string ShortNumber(double value) { return Shortest(value); }
std::string ShortNumber(float value) { return Shortest(value); }

std::string RoundedNumber(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", value);
  return buffer;
}

}  // namespace taxirl
