// The CURVE key files of `taxi keygen`, written through the FileSystem seam
// (common/files/file_system.h); common/wire/curve_keys.h makes the keys and reads the files.
//
// Thread safety: free functions without shared state.
#pragma once

#include <string>

#include "common/base/status.h"
#include "common/files/file_system.h"
#include "common/wire/curve_keys.h"

namespace taxirl {

// Writes DIR/NAME.key (mode 0600: `public-key = <z85>` and `secret-key = <z85>`) and
// DIR/NAME.pub (mode 0644: `public-key = <z85>`), each with WriteFileAtomically: the .key is
// created 0600 before it holds a byte, and the umask is never touched. Existing files are
// replaced, and a replaced .key is a new file of mode 0600 whatever the old one's mode was:
// writing keys over keys is the caller's decision (`taxi keygen` refuses it without
// --force), and the result must be as private as fresh keys. The .key is written first, so
// a failure leaves no .pub without its secret.
Status WriteCurveKeyFiles(const std::string& directory, const std::string& name,
                          const CurveKeyPair& keys, FileSystem& file_system = PosixFileSystem());

}  // namespace taxirl
