// CURVE key pairs and key files. libzmq provides the key generation and the Z85 codec.
#include "common/wire/curve_keys.h"

#include <zmq.h>

#include <cstdint>
#include <fstream>
#include <utility>

namespace taxirl {
namespace {

bool IsZ85Key(const std::string& key) {
  if (key.size() != kZ85KeyLength) return false;
  uint8_t binary[kBinaryKeyLength];
  return zmq_z85_decode(binary, key.c_str()) != nullptr;
}

std::string Trim(const std::string& text) {
  const auto begin = text.find_first_not_of(" \t\r\"");
  if (begin == std::string::npos) return "";
  const auto end = text.find_last_not_of(" \t\r\"");
  return text.substr(begin, end - begin + 1);
}

// Reads `name = value` and bare-key lines; lines starting with `#` are comments.
Result<std::vector<std::pair<std::string, std::string>>> ReadKeyLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::IoError("cannot read key file " + path);
  std::vector<std::pair<std::string, std::string>> lines;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    // '#' and '=' are Z85 digits: a comment is a whole line, and only a known name
    // before the first '=' makes it a `name = value` line.
    line = Trim(line);
    if (line.empty() || line[0] == '#') continue;
    std::string name, value;
    const auto equals = line.find('=');
    const std::string before = equals == std::string::npos ? "" : Trim(line.substr(0, equals));
    if (before == "public-key" || before == "secret-key") {
      name = before;
      value = Trim(line.substr(equals + 1));
    } else {
      name = "public-key";
      value = line;
    }
    if (!IsZ85Key(value)) {
      return Status::InvalidArgument(path + ":" + std::to_string(number) +
                                     ": wanted a 40-character Z85 CURVE key, got '" + value + "'");
    }
    lines.emplace_back(name, value);
  }
  return lines;
}

}  // namespace

Result<CurveKeyPair> GenerateCurveKeyPair() {
  char public_key[kZ85KeyLength + 1];
  char secret_key[kZ85KeyLength + 1];
  if (zmq_curve_keypair(public_key, secret_key) != 0) {
    return Status::FailedPrecondition(std::string("zmq_curve_keypair failed: ") +
                                      zmq_strerror(zmq_errno()));
  }
  return CurveKeyPair{public_key, secret_key};
}

Result<CurveKeyPair> ReadCurveKeyPair(const std::string& path) {
  auto lines = ReadKeyLines(path);
  if (!lines.ok()) return lines.status();
  CurveKeyPair keys;
  for (const auto& [name, value] : *lines) {
    if (name == "public-key") keys.public_key = value;
    if (name == "secret-key") keys.secret_key = value;
  }
  if (keys.public_key.empty() || keys.secret_key.empty()) {
    return Status::InvalidArgument(
        path +
        ": wanted `public-key = ...` and `secret-key = ...` lines (taxi keygen writes them)");
  }
  return keys;
}

Result<std::vector<std::string>> ReadCurvePublicKeys(const std::string& path) {
  auto lines = ReadKeyLines(path);
  if (!lines.ok()) return lines.status();
  std::vector<std::string> keys;
  for (const auto& [name, value] : *lines) {
    if (name == "public-key") keys.push_back(value);
  }
  if (keys.empty()) return Status::InvalidArgument(path + ": no public key in the file");
  return keys;
}

}  // namespace taxirl
