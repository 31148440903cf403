// The CURVE settings of a program from its key-file options, in one place: taxi-learner
// (--curve-key, --curve-allowed), taxi-worker and taxi status (--curve-key,
// --curve-server-key). Both files or neither: one alone is a usage error, not plain TCP.
//
// The errors are InvalidArgument with the option names and the file's problem, for the
// caller to print and exit 2 with.
#pragma once

#include <string>

#include "common/base/status.h"
#include "common/wire/curve_keys.h"
#include "common/wire/transport.h"

namespace taxirl {

// The learner's side: its key pair file and the file of allowed client public keys. Both
// empty: plain TCP (ServerSecurity without keys).
Result<ServerSecurity> LoadServerSecurity(const std::string& key_pair_file,
                                          const std::string& allowed_keys_file);

// A client's side: its key pair file and the file holding the learner's public key. Both
// empty: plain TCP.
Result<ClientSecurity> LoadClientSecurity(const std::string& key_pair_file,
                                          const std::string& server_key_file);

// True for endpoints no other machine can reach: tcp:// on 127.0.0.0/8, ::1 or
// localhost, and ipc:// or inproc://. "tcp://*:P", "tcp://0.0.0.0:P", an interface name or
// any other address is not.
bool IsLocalEndpoint(const std::string& endpoint);

enum class PlainBind {
  kLocalOnly,  // the default (SPEC 6): plain TCP only where no other machine can reach it
  kAllowed,    // --insecure
};

// OK when `security` turns CURVE on, the endpoint is local, or `plain` is kAllowed;
// otherwise InvalidArgument saying how to turn CURVE on (taxi keygen, the key options) or
// to pass --insecure.
Status CheckPlainBind(const std::string& endpoint, const ServerSecurity& security, PlainBind plain);

}  // namespace taxirl
