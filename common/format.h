// Short number formatting for people: the shortest text that reads back as the same
// double ("0.8", "1e-05", "0.0014"), as `--print-config`, the reports and GameConfig's
// description use it. Reentrant.
#pragma once

#include <string>

namespace taxirl {

std::string ShortNumber(double value);

}  // namespace taxirl
