// taxi status: asks a running learner for its stats over its own protocol (a StatsRequest
// envelope), prints them and exits 0 when it answers in time, 1 otherwise. This is the
// health check of the container image and the Kubernetes probes:
//   taxi status --connect tcp://127.0.0.1:5555

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "common/base/json_text.h"
#include "common/cli/cli.h"
#include "common/wire/curve_setup.h"
#include "common/wire/transport.h"
#include "common/wire/wire_codec.h"
#include "deploy/cli/commands.h"
#include "learner/service/stats_wire.h"

namespace taxirl::commands {

namespace {

void PrintJson(const wire::StatsReply& reply) {
  const TrainingStats s = StatsFromWire(reply);
  // Before the first exact check score and gap are NaN, which nlohmann writes as null.
  nlohmann::ordered_json report;
  report["version"] = s.version;
  report["workers_alive"] = s.workers_alive;
  AddCountsToJson(s, &report);
  report["score"] = s.score.score;
  report["gap"] = s.score.gap;
  report["solved"] = s.score.solved;
  report["finished"] = s.finished;
  report["steps_per_second"] = s.steps_per_second;
  report["algorithm"] = reply.algorithm();
  report["game"] = reply.game();
  std::cout << JsonText(report) << std::endl;
}

void PrintText(const std::string& endpoint, const wire::StatsReply& reply) {
  const TrainingStats s = StatsFromWire(reply);
  std::printf(
      "learner at %s: %s on %s%s\n  version %lld, %d workers alive, %lld env steps, "
      "score %.3f (gap %.3f)\n  rejected %s; %s\n  refused %s\n",
      endpoint.c_str(), reply.algorithm().c_str(), reply.game().c_str(),
      s.finished ? " (finished)" : "", static_cast<long long>(s.version), s.workers_alive,
      static_cast<long long>(s.env_steps), s.score.score, s.score.gap,
      RefusalPhrase(s, Refusal::kPush).c_str(), RefusalPhrase(s, Refusal::kFrame).c_str(),
      RefusalPhrase(s, Refusal::kConnection).c_str());
}

// Sends a StatsRequest and waits for the StatsReply until `deadline`: the reply, nothing
// (no answer in time), or the error that ended the wait.
Result<std::optional<wire::StatsReply>> AskForStats(
    ClientTransport* client, std::chrono::steady_clock::time_point deadline) {
  wire::Envelope envelope;
  envelope.mutable_stats_request();
  if (Status sent = client->Send(EncodeEnvelope(&envelope)); !sent.ok()) return sent;
  while (std::chrono::steady_clock::now() < deadline) {
    auto frame = client->Receive(std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now()));
    if (!frame.ok()) return frame.status();
    if (!frame->has_value()) break;
    if (!DecodeEnvelope(**frame, &envelope).ok()) continue;
    if (envelope.has_error()) {
      return Status::FailedPrecondition("the learner said: " + envelope.error().message());
    }
    if (envelope.has_stats_reply()) return std::optional(envelope.stats_reply());
    // A heartbeat or the like: wait on.
  }
  return std::optional<wire::StatsReply>();
}

}  // namespace

int LearnerStatus(int argc, const char* const* argv) {
  CLI::App app("Ask a running taxi-learner for its stats; exit 0 when it answers.", argv[0]);
  bool quiet = true;
  bool json = false;
  std::string endpoint = "tcp://127.0.0.1:5555";
  int64_t timeout_ms = 1000;
  std::string curve_key, curve_server_key;
  cli::AddStandardOptions(&app, &quiet);
  app.add_option("--connect", endpoint, "The learner's endpoint")->capture_default_str();
  app.add_option("--timeout-ms", timeout_ms, "How long to wait for the answer")
      ->check(CLI::Range(int64_t{1}, int64_t{3'600'000}))
      ->capture_default_str();
  app.add_option("--curve-key", curve_key, "CURVE key pair of this client (taxi keygen)");
  app.add_option("--curve-server-key", curve_server_key, "The learner's public key file");
  app.add_flag("--json", json, "Print the stats as one JSON object");
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  cli::PrintEffectiveOptions(app, quiet);

  Result<ClientSecurity> security = LoadClientSecurity(curve_key, curve_server_key);
  if (!security.ok()) {
    std::cerr << argv[0] << ": error: " << security.status().message() << "\n";
    return cli::kExitUsage;
  }
  auto client = ConnectZmqClient(endpoint, *security);
  if (!client.ok()) {
    std::cerr << argv[0] << ": " << client.status().message() << "\n";
    return cli::kExitFailure;
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  auto stats = AskForStats(client->get(), deadline);
  if (!stats.ok()) {
    std::cerr << argv[0] << ": " << stats.status().message() << "\n";
    return cli::kExitFailure;
  }
  if (!stats->has_value()) {
    std::cerr << argv[0] << ": no answer from " << endpoint << " within " << timeout_ms << " ms\n";
    return cli::kExitFailure;
  }
  if (json) {
    PrintJson(**stats);
  } else {
    PrintText(endpoint, **stats);
  }
  return cli::kExitOk;
}

}  // namespace taxirl::commands
