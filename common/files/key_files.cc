#include "common/files/key_files.h"

namespace taxirl {

Status WriteCurveKeyFiles(const std::string& directory, const std::string& name,
                          const CurveKeyPair& keys, FileSystem& file_system) {
  const std::string secret =
      "# taxirl CURVE key pair: keep this file secret\n"
      "public-key = " +
      keys.public_key + "\nsecret-key = " + keys.secret_key + "\n";
  if (Status status = WriteFileAtomically(file_system, directory + "/" + name + ".key", secret,
                                          FileAccess::kOwnerOnly);
      !status.ok()) {
    return status;
  }
  return WriteFileAtomically(file_system, directory + "/" + name + ".pub",
                             "public-key = " + keys.public_key + "\n", FileAccess::kShared);
}

}  // namespace taxirl
