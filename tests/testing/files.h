// Reading a file whole in tests: the one copy.
#pragma once

#include <filesystem>
#include <string>

namespace taxirl::testutil {

// The bytes of the file at `path`; "" when it cannot be read (a test that needs the file
// asserts on what it expected to find there).
std::string ReadFile(const std::filesystem::path& path);

}  // namespace taxirl::testutil
