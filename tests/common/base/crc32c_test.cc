#include "common/base/crc32c.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <span>
#include <string>

#include "common/base/random.h"

namespace taxirl {
namespace {

TEST(Crc32cTest, MatchesTheStandardCheckValue) {
  const std::string text = "123456789";
  EXPECT_EQ(Crc32c(text), 0xE3069283u);
  EXPECT_EQ(Crc32c(std::string()), 0u);
  // 32 zero bytes: the iSCSI test vector (RFC 3720 B.4).
  EXPECT_EQ(Crc32c(std::string(32, '\0')), 0x8A9136AAu);
}

// The bit-at-a-time definition, against the table and the hardware instruction, for every
// length up to 64 and every start offset of 8 (the word loop and the byte tail).
TEST(Crc32cTest, MatchesTheBitwiseDefinitionAtEveryLengthAndAlignment) {
  auto bitwise = [](std::span<const char> bytes) {
    uint32_t crc = 0xFFFFFFFFu;
    for (char c : bytes) {
      crc ^= static_cast<uint8_t>(c);
      for (int bit = 0; bit < 8; ++bit) crc = (crc & 1u) ? (crc >> 1) ^ 0x82F63B78u : crc >> 1;
    }
    return crc ^ 0xFFFFFFFFu;
  };
  std::string data(80, '\0');
  Rng rng(5);
  for (char& c : data) c = static_cast<char>(rng.UniformInt(256));
  for (size_t offset = 0; offset < 8; ++offset) {
    for (size_t length = 0; length <= 64; ++length) {
      const std::span<const char> bytes(data.data() + offset, length);
      ASSERT_EQ(Crc32c(bytes), bitwise(bytes)) << "offset " << offset << ", length " << length;
    }
  }
}

}  // namespace
}  // namespace taxirl
