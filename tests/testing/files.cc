#include "tests/testing/files.h"

#include <fstream>
#include <iterator>

namespace taxirl::testutil {

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace taxirl::testutil
