// Number formatting for people. ShortNumber: the shortest text that reads back as the same
// number ("0.8", "1e-05", "0.0014"), as `--print-config`, the reports, the error messages
// and GameConfig's description use it. A float is written as the float it is (0.99f is
// "0.99", not the double 0.9900000095367432). Reentrant.
#pragma once

#include <string>

namespace taxirl {

std::string ShortNumber(double value);
std::string ShortNumber(float value);

// At most six significant digits ("%g": -2.3, 1e+06), for sums and measurements whose last
// bits are rounding noise: an episode's return of -0.1 steps shows "-0.3", not
// "-0.30000000000000004".
std::string RoundedNumber(double value);

}  // namespace taxirl
