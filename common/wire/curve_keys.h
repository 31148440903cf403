// CURVE keys (ZeroMQ's CurveZMQ, RFC 26): making a key pair and reading the key files of
// `taxi keygen`. The transport (common/wire/transport.h) takes the keys; this file reads
// them, common/files/key_files.h writes them.
//
// Thread safety: free functions without shared state.
#pragma once

#include <string>
#include <vector>

#include "common/base/status.h"

namespace taxirl {

// Z85 text of a 32-byte CURVE key (RFC 32), and the key itself.
inline constexpr int kZ85KeyLength = 40;
inline constexpr int kBinaryKeyLength = 32;

// A CURVE key pair, both keys Z85-encoded (40 characters).
struct CurveKeyPair {
  std::string public_key;
  std::string secret_key;
};

// A fresh CURVE key pair (zmq_curve_keypair). Fails when libzmq was built without CURVE.
Result<CurveKeyPair> GenerateCurveKeyPair();

// Key files, as `taxi keygen --out DIR --name NAME` writes them (common/files/key_files.h):
//   NAME.key  (mode 0600): two lines `public-key = <z85>` and `secret-key = <z85>`;
//   NAME.pub (mode 0644): one line `public-key = <z85>`.
// A list of allowed clients is any file of such lines, `#` comments allowed (the .pub
// files concatenated); bare 40-character Z85 keys on a line are accepted as well.
// (Comments are whole lines: '#' is also a Z85 digit.)
Result<CurveKeyPair> ReadCurveKeyPair(const std::string& path);
Result<std::vector<std::string>> ReadCurvePublicKeys(const std::string& path);

}  // namespace taxirl
