// libFuzzer target: any bytes as a --config file (CheckConfigText): an error or OK, never
// a crash, and every error message printable.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <set>
#include <string>
#include <string_view>

#include "common/cli/config_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::set<std::string> kKnown = {"game",  "gamma",         "hidden",    "seed",
                                               "quiet", "learning-rate", "checkpoint"};
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const taxirl::Status status = taxirl::CheckConfigText(text, "fuzz", kKnown);
  for (char c : status.message()) {
    if (c < 0x20 || c >= 0x7F) std::abort();  // a message a terminal cannot show
  }
  return 0;
}
