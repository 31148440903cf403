// The `--config FILE` format, checked strictly before the command-line library reads it
// (SPEC 7: an unknown key or a malformed line is an error naming the file and the line).
//
// A config file is text, one entry per line:
//   option = value      the long option's name without "--" (as printed at start)
//   # comment, ; comment, or an empty line
//   [default]           the only section (the command-line library writes none)
// CLI11 parses the values afterwards and checks them as it checks flags; this check only
// makes sure no line is silently dropped. Pure functions, no I/O besides ReadConfigFile.
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <string_view>

#include "common/base/status.h"

namespace taxirl {

// No config file is larger; a bigger one (or a device, a FIFO) is refused before reading.
inline constexpr uint64_t kMaxConfigFileBytes = uint64_t{1} << 20;

// OK when every line of `text` is empty, a comment, "[default]", or `key = value` with a
// key in `known_options` and a value that is UTF-8 text. Otherwise InvalidArgument:
// "<origin> line N: ..." saying what was found (printable, at most 60 characters of it) and,
// for an unknown key, the closest known one when it is near.
Status CheckConfigText(std::string_view text, const std::string& origin,
                       const std::set<std::string>& known_options);

// The content of the config file at `path`: a regular file of at most kMaxConfigFileBytes.
Result<std::string> ReadConfigFile(const std::string& path);

}  // namespace taxirl
