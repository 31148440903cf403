// libFuzzer target: any bytes as a checkpoint file (ParseCheckpoint checks every byte and
// every invariant). The seed corpus holds real checkpoints, so mutations reach the codec
// past the header and the checksum (the fuzzer learns to fix the CRC only by luck, so the
// target also tries the payload with a correct header).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>

#include "common/base/crc32c.h"
#include "common/files/checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace taxirl;
  const std::span<const char> bytes(reinterpret_cast<const char*>(data), size);
  (void)ParseCheckpoint(bytes, "fuzz");
  // The same bytes as a payload behind a valid header: reaches the proto and invariants.
  std::string framed(kCheckpointHeaderSize, '\0');
  framed.append(bytes.data(), bytes.size());
  std::memcpy(framed.data(), kCheckpointMagic, sizeof kCheckpointMagic);
  const uint32_t version = kCheckpointFormatVersion;
  const uint32_t crc = Crc32c(bytes);
  const uint64_t length = size;
  for (int i = 0; i < 4; ++i) framed[8 + i] = static_cast<char>((version >> (8 * i)) & 0xFF);
  for (int i = 0; i < 4; ++i) framed[12 + i] = static_cast<char>((crc >> (8 * i)) & 0xFF);
  for (int i = 0; i < 8; ++i) framed[16 + i] = static_cast<char>((length >> (8 * i)) & 0xFF);
  (void)ParseCheckpoint(framed, "fuzz-framed");
  return 0;
}
