// Secure by default: which endpoints may be bound without CURVE, and the
// one loader of key files.
#include "common/wire/curve_setup.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "common/files/key_files.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;

TEST(CurveSetupTest, LocalEndpointsAreLoopbackIpcAndInproc) {
  for (const char* endpoint :
       {"tcp://127.0.0.1:5555", "tcp://127.0.0.1:*", "tcp://127.1.2.3:0", "tcp://localhost:5555",
        "tcp://[::1]:5555", "ipc:///tmp/x.sock", "inproc://learner"}) {
    EXPECT_TRUE(IsLocalEndpoint(endpoint)) << endpoint;
  }
  for (const char* endpoint :
       {"tcp://*:5555", "tcp://0.0.0.0:5555", "tcp://eth0:5555", "tcp://10.0.0.1:5555",
        "tcp://128.0.0.1:5555", "tcp://127.0.0.1.evil.com:5555", "tcp://127.0.0:5555",
        "tcp://[::]:5555", "tcp://127.0.0.1", "tcp://127.0.0.256:1", "udp://127.0.0.1:5",
        "tcp://127.0.0.1;10.0.0.1:5555", ""}) {
    EXPECT_FALSE(IsLocalEndpoint(endpoint)) << endpoint;
  }
}

TEST(CurveSetupTest, APlainNonLoopbackBindIsRefusedWithHowToFixIt) {
  const Status status = CheckPlainBind("tcp://0.0.0.0:5555", {}, PlainBind::kLocalOnly);
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("taxi keygen"));
  EXPECT_THAT(status.message(), HasSubstr("--curve-key"));
  EXPECT_THAT(status.message(), HasSubstr("--curve-allowed"));
  EXPECT_THAT(status.message(), HasSubstr("--insecure"));
  EXPECT_TRUE(CheckPlainBind("tcp://0.0.0.0:5555", {}, PlainBind::kAllowed).ok());
  EXPECT_TRUE(CheckPlainBind("tcp://127.0.0.1:5555", {}, PlainBind::kLocalOnly).ok());
  ServerSecurity curve;
  curve.server_keys = CurveKeyPair{};
  EXPECT_TRUE(CheckPlainBind("tcp://*:5555", curve, PlainBind::kLocalOnly).ok());
}

TEST(CurveSetupTest, KeyFilesAreBothOrNeitherAndLoaded) {
  EXPECT_FALSE(LoadServerSecurity("", "").value().server_keys.has_value());
  EXPECT_TRUE(LoadClientSecurity("", "").value().server_public_key.empty());
  const Result<ServerSecurity> one = LoadServerSecurity("a.key", "");
  ASSERT_FALSE(one.ok());
  EXPECT_THAT(one.status().message(), HasSubstr("required both or neither"));
  EXPECT_FALSE(LoadClientSecurity("", "b.pub").ok());

  const std::filesystem::path folder =
      std::filesystem::temp_directory_path() / ("curve_setup_test." + std::to_string(::getpid()));
  std::filesystem::create_directories(folder);
  Result<CurveKeyPair> learner = GenerateCurveKeyPair();
  Result<CurveKeyPair> worker = GenerateCurveKeyPair();
  ASSERT_TRUE(learner.ok() && worker.ok());
  ASSERT_TRUE(WriteCurveKeyFiles(folder.string(), "learner", *learner).ok());
  ASSERT_TRUE(WriteCurveKeyFiles(folder.string(), "worker", *worker).ok());
  const std::string dir = folder.string() + "/";
  const Result<ServerSecurity> server = LoadServerSecurity(dir + "learner.key", dir + "worker.pub");
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  EXPECT_EQ(server->server_keys->public_key, learner->public_key);
  EXPECT_EQ(server->allowed_client_keys, std::vector<std::string>{worker->public_key});
  const Result<ClientSecurity> client = LoadClientSecurity(dir + "worker.key", dir + "learner.pub");
  ASSERT_TRUE(client.ok()) << client.status().ToString();
  EXPECT_EQ(client->server_public_key, learner->public_key);
  const Result<ClientSecurity> missing = LoadClientSecurity(dir + "nope.key", dir + "learner.pub");
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("--curve-key"));
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace taxirl
