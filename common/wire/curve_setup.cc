#include "common/wire/curve_setup.h"

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

namespace taxirl {
namespace {

Status BothOrNeither(const std::string& first_option, const std::string& first,
                     const std::string& second_option, const std::string& second) {
  if (first.empty() == second.empty()) return Status::Ok();
  return Status::InvalidArgument(first_option + " and " + second_option +
                                 ": required both or neither, got only " +
                                 (first.empty() ? second_option : first_option));
}

// The two files of one side's CURVE set-up: its own key pair (--curve-key) and the public
// keys of the other side.
struct CurveFiles {
  CurveKeyPair own;
  std::vector<std::string> public_keys;
};

// Reads both files, or neither when neither is given (nullopt); one without the other is
// bad usage. Errors name the option whose file failed.
Result<std::optional<CurveFiles>> ReadCurveFiles(const std::string& key_pair_file,
                                                 const std::string& public_keys_option,
                                                 const std::string& public_keys_file) {
  if (Status status =
          BothOrNeither("--curve-key", key_pair_file, public_keys_option, public_keys_file);
      !status.ok()) {
    return status;
  }
  if (key_pair_file.empty()) return std::optional<CurveFiles>();
  Result<CurveKeyPair> keys = ReadCurveKeyPair(key_pair_file);
  if (!keys.ok()) return Status::InvalidArgument("--curve-key: " + keys.status().message());
  Result<std::vector<std::string>> public_keys = ReadCurvePublicKeys(public_keys_file);
  if (!public_keys.ok()) {
    return Status::InvalidArgument(public_keys_option + ": " + public_keys.status().message());
  }
  return std::optional<CurveFiles>(CurveFiles{*keys, *public_keys});
}

}  // namespace

Result<ServerSecurity> LoadServerSecurity(const std::string& key_pair_file,
                                          const std::string& allowed_keys_file) {
  Result<std::optional<CurveFiles>> files =
      ReadCurveFiles(key_pair_file, "--curve-allowed", allowed_keys_file);
  if (!files.ok()) return files.status();
  ServerSecurity security;
  if (!*files) return security;
  security.server_keys = (*files)->own;
  security.allowed_client_keys = (*files)->public_keys;
  return security;
}

Result<ClientSecurity> LoadClientSecurity(const std::string& key_pair_file,
                                          const std::string& server_key_file) {
  Result<std::optional<CurveFiles>> files =
      ReadCurveFiles(key_pair_file, "--curve-server-key", server_key_file);
  if (!files.ok()) return files.status();
  ClientSecurity security;
  if (!*files) return security;
  const std::vector<std::string>& server = (*files)->public_keys;
  if (server.size() != 1) {
    return Status::InvalidArgument("--curve-server-key '" + server_key_file +
                                   "': required exactly one public key, got " +
                                   std::to_string(server.size()));
  }
  security.client_keys = (*files)->own;
  security.server_public_key = server.front();
  return security;
}

bool IsLocalEndpoint(const std::string& endpoint) {
  if (endpoint.rfind("ipc://", 0) == 0 || endpoint.rfind("inproc://", 0) == 0) return true;
  if (endpoint.rfind("tcp://", 0) != 0) return false;
  std::string host = endpoint.substr(6);
  // "source;destination" is a connect form, never a bind; refuse to guess.
  if (host.find(';') != std::string::npos) return false;
  const size_t colon = host.rfind(':');
  if (colon == std::string::npos) return false;
  host = host.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  if (host == "localhost" || host == "::1") return true;
  // 127.0.0.0/8, written as four decimal numbers.
  int parts = 0;
  size_t start = 0;
  while (start <= host.size()) {
    const size_t dot = std::min(host.find('.', start), host.size());
    const std::string part = host.substr(start, dot - start);
    if (part.empty() || part.size() > 3 ||
        part.find_first_not_of("0123456789") != std::string::npos || std::stoi(part) > 255) {
      return false;
    }
    if (parts == 0 && part != "127") return false;
    ++parts;
    start = dot + 1;
    if (dot == host.size()) break;
  }
  return parts == 4;
}

Status CheckPlainBind(const std::string& endpoint, const ServerSecurity& security,
                      PlainBind plain) {
  if (security.server_keys || plain == PlainBind::kAllowed || IsLocalEndpoint(endpoint)) {
    return Status::Ok();
  }
  return Status::InvalidArgument(
      "--bind " + endpoint +
      ": required CURVE for an address other machines can reach, got plain TCP. Make keys "
      "with `taxi keygen --out DIR --name learner` (and one per worker), then give "
      "--curve-key DIR/learner.key --curve-allowed FILE (the workers' .pub files "
      "concatenated); or bind tcp://127.0.0.1:PORT; or pass --insecure to accept "
      "unauthenticated traffic");
}

}  // namespace taxirl
