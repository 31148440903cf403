// CURVE key files: the secret file is created 0600 without touching the umask, an existing
// one is replaced by a new 0600 file, and both go through the FileSystem seam.

#include "common/files/key_files.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tests/testing/fault_file_system.h"

namespace taxirl {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testutil::FaultFileSystem;

// A fixed, valid pair (the Z85 test vectors of ZeroMQ's curve_keygen), so that the tests
// need no CURVE-enabled libzmq.
CurveKeyPair Keys() {
  return {"Yne@$w-vo<fVvi]a<NY6T1ed:M$fCG*[IaLV{hID", "D:)Q[IlAW!ahhC2ac:9*A}h:p?([4%wOTJ%JR%cs"};
}

TEST(CurveKeysTest, TheSecretFileIsOwnerOnlyAndThePublicFileShared) {
  FaultFileSystem file_system;
  file_system.AddFolder("/keys");
  ASSERT_TRUE(WriteCurveKeyFiles("/keys", "learner", Keys(), file_system).ok());
  EXPECT_EQ(file_system.access("/keys/learner.key"), FileAccess::kOwnerOnly);
  EXPECT_EQ(file_system.access("/keys/learner.pub"), FileAccess::kShared);
  EXPECT_THAT(file_system.files().at("/keys/learner.key"),
              HasSubstr("secret-key = " + Keys().secret_key + "\n"));
  EXPECT_EQ(file_system.files().at("/keys/learner.pub"),
            "public-key = " + Keys().public_key + "\n");
  EXPECT_EQ(file_system.files().size(), 2u);  // no temporary file left
}

TEST(CurveKeysTest, AFailedSecretFileLeavesNoPublicFile) {
  FaultFileSystem file_system;
  file_system.AddFolder("/keys");
  file_system.faults.fail_sync = true;
  const Status status = WriteCurveKeyFiles("/keys", "learner", Keys(), file_system);
  EXPECT_THAT(status.message(), HasSubstr("'/keys/learner.key' not written"));
  EXPECT_TRUE(file_system.files().empty());
}

// On the real file system: an existing key file readable by everyone is replaced by a new
// file of mode 0600, and the process's umask is as it was.
TEST(CurveKeysTest, AnExistingKeyFileIsReplacedByAPrivateOne) {
  std::string pattern = (fs::temp_directory_path() / "taxirl-keys-XXXXXX").string();
  ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
  const std::string folder = pattern;
  const std::string secret = folder + "/worker.key";
  { std::ofstream(secret) << "old keys\n"; }
  ASSERT_EQ(::chmod(secret.c_str(), 0644), 0);
  const mode_t umask_before = ::umask(022);
  ::umask(umask_before);

  const Status status = WriteCurveKeyFiles(folder, "worker", Keys());

  const mode_t umask_after = ::umask(022);
  ::umask(umask_after);
  struct stat info {};
  const bool stated = ::stat(secret.c_str(), &info) == 0;
  const Result<CurveKeyPair> read = ReadCurveKeyPair(secret);
  fs::remove_all(folder);
  ASSERT_TRUE(status.ok()) << status.message();
  ASSERT_TRUE(stated);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
  EXPECT_EQ(umask_after, umask_before);
  ASSERT_TRUE(read.ok()) << read.status().message();
  EXPECT_EQ(read->secret_key, Keys().secret_key);
}

}  // namespace
}  // namespace taxirl
