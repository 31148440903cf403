#include "common/base/crc32c.h"

#if defined(__SSE4_2__)
#include <nmmintrin.h>
#endif

#include <array>
#include <cstring>

namespace taxirl {
namespace {

constexpr std::array<uint32_t, 256> MakeCrc32cTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t byte = 0; byte < 256; ++byte) {
    uint32_t crc = byte;
    for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0x82F63B78u & (0u - (crc & 1u)));
    table[byte] = crc;
  }
  return table;
}
constexpr std::array<uint32_t, 256> kCrc32cTable = MakeCrc32cTable();

}  // namespace

uint32_t Crc32c(std::span<const char> bytes) {
  uint32_t crc = 0xFFFFFFFFu;
  size_t i = 0;
#if defined(__SSE4_2__)
  // SSE4.2's crc32 instruction computes exactly this polynomial, 8 bytes at a time (about
  // 20x the table's speed: a 3 MB one-hot checkpoint checks in under 1 ms).
  uint64_t crc64 = crc;
  for (; i + 8 <= bytes.size(); i += 8) {
    uint64_t word;
    std::memcpy(&word, bytes.data() + i, sizeof word);
    crc64 = _mm_crc32_u64(crc64, word);
  }
  crc = static_cast<uint32_t>(crc64);
#endif
  for (; i < bytes.size(); ++i) {
    crc = (crc >> 8) ^ kCrc32cTable[(crc ^ static_cast<uint8_t>(bytes[i])) & 0xFFu];
  }
  return crc ^ 0xFFFFFFFFu;
}

}  // namespace taxirl
