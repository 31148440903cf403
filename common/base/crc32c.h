// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), as iSCSI and LevelDB use it: the
// checksum of checkpoint payloads. Crc32c("123456789") == 0xE3069283.
//
// Pure and reentrant. With SSE4.2 the crc32 instruction does 8 bytes at a time.
#pragma once

#include <cstdint>
#include <span>

namespace taxirl {

uint32_t Crc32c(std::span<const char> bytes);

}  // namespace taxirl
