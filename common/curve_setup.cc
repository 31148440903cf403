#include "common/curve_setup.h"

#include <algorithm>

namespace taxirl {
namespace {

Status BothOrNeither(const std::string& first_option, const std::string& first,
                     const std::string& second_option, const std::string& second) {
  if (first.empty() == second.empty()) return Status::Ok();
  return Status::InvalidArgument(first_option + " and " + second_option +
                                 ": required both or neither, got only " +
                                 (first.empty() ? second_option : first_option));
}

}  // namespace

Result<ServerSecurity> LoadServerSecurity(const std::string& key_pair_file,
                                          const std::string& allowed_keys_file) {
  if (Status status =
          BothOrNeither("--curve-key", key_pair_file, "--curve-allowed", allowed_keys_file);
      !status.ok()) {
    return status;
  }
  ServerSecurity security;
  if (key_pair_file.empty()) return security;
  Result<CurveKeyPair> keys = ReadCurveKeyPair(key_pair_file);
  if (!keys.ok()) return Status::InvalidArgument("--curve-key: " + keys.status().message());
  Result<std::vector<std::string>> allowed = ReadCurvePublicKeys(allowed_keys_file);
  if (!allowed.ok()) {
    return Status::InvalidArgument("--curve-allowed: " + allowed.status().message());
  }
  security.server_keys = *keys;
  security.allowed_client_keys = *allowed;
  return security;
}

Result<ClientSecurity> LoadClientSecurity(const std::string& key_pair_file,
                                          const std::string& server_key_file) {
  if (Status status =
          BothOrNeither("--curve-key", key_pair_file, "--curve-server-key", server_key_file);
      !status.ok()) {
    return status;
  }
  ClientSecurity security;
  if (key_pair_file.empty()) return security;
  Result<CurveKeyPair> keys = ReadCurveKeyPair(key_pair_file);
  if (!keys.ok()) return Status::InvalidArgument("--curve-key: " + keys.status().message());
  Result<std::vector<std::string>> server = ReadCurvePublicKeys(server_key_file);
  if (!server.ok()) {
    return Status::InvalidArgument("--curve-server-key: " + server.status().message());
  }
  if (server->size() != 1) {
    return Status::InvalidArgument("--curve-server-key '" + server_key_file +
                                   "': required exactly one public key, got " +
                                   std::to_string(server->size()));
  }
  security.client_keys = *keys;
  security.server_public_key = server->front();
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
