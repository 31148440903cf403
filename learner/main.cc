// taxi-learner: the parameter server of distributed A3C (SPEC 6). Parses the options, binds
// the endpoint, runs LearnerService until training is over, prints the report.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "common/checkpoint.h"
#include "common/cli.h"
#include "common/curve_setup.h"
#include "common/frame_limits.h"
#include "common/process_limits.h"
#include "common/processor_affinity.h"
#include "common/stop_signal.h"
#include "common/train_flags.h"
#include "common/transport.h"
#include "learner/dashboard.h"
#include "learner/learner_service.h"
#include "learner/run_folder.h"
#include "learner/training_report.h"

int main(int argc, char** argv) {
  using namespace taxirl;
  std::atomic<bool>* const stop_requested = InstallStopSignalHandlers();
  CLI::App app("taxi-learner: the parameter server of distributed A3C; workers connect to it.",
               "taxi-learner");
  bool quiet = false;
  bool json = false;
  std::string log_level = "info";
  std::string http;
  bool http_public = false;
  bool insecure = false;
  bool force = false;
  int cpu = -1;
  TrainOptions options;
  LearnerOptions learner;
  cli::AddStandardOptions(&app, &quiet);
  AddTrainOptions(&app, &options);
  AddLearnerOptions(&app, &learner);
  std::optional<cli::HelpGroup> group;
  group.emplace(&app, cli::kRunGroup);
  app.add_option("--cpu", cpu, "Run on this processor only (0-based among the allowed; -1: any)")
      ->capture_default_str();
  group.emplace(&app, cli::kOutputGroup);
  app.add_flag("--force", force, "Overwrite an existing --checkpoint file (without --resume)");
  app.add_flag("--json", json, "End with one JSON object on stdout instead of the report");
  app.add_option("--log-level", log_level, "Log level on stderr")
      ->transform(cli::ChoiceOf({"debug", "info", "warn", "error"}))
      ->capture_default_str();
  group.emplace(&app, cli::kServiceGroup);
  app.add_flag("--insecure", insecure,
               "Allow a plain (unauthenticated, unencrypted) bind to a non-loopback address");
  app.add_option("--http", http,
                 "Serve the live dashboard, /metrics and /healthz at ADDRESS:PORT (loopback, "
                 "e.g. 127.0.0.1:8080; port 0 picks a free one and logs it)");
  app.add_flag("--http-public", http_public,
               "Allow --http on a non-loopback address (needs --curve-key)");
  group.reset();
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  DashboardOptions dashboard_options;
  if (!http.empty()) {
    auto parsed = ParseHttpAddress(http);
    Status status = parsed.status();
    if (parsed.ok()) {
      dashboard_options = *parsed;
      if (http_public) dashboard_options.exposure = DashboardOptions::Exposure::kAnyAddress;
      status = CheckDashboardExposure(dashboard_options, !learner.curve_key.empty());
    }
    if (!status.ok()) {
      std::cerr << "taxi-learner: error: --" << status.message() << "\n";
      return cli::kExitUsage;
    }
  }
  for (Status status : {options.Validate(), learner.Validate()}) {
    if (!status.ok()) {
      std::cerr << "taxi-learner: error: " << status.message() << "\n";
      return cli::kExitUsage;
    }
  }
  // Every gradient is one message: a network whose push cannot be one is refused (row 13).
  const Result<int64_t> frame_limit = FrameLimitBytes(options.network_shape());
  if (!frame_limit.ok()) {
    std::cerr << "taxi-learner: error: " << frame_limit.status().message() << "\n";
    return cli::kExitUsage;
  }
  // Before ZeroMQ or the dashboard start a thread, so that every thread follows.
  if (cpu >= 0) {
    if (Status status = PinToProcessor(cpu); !status.ok()) {
      std::cerr << "taxi-learner: error: " << status.message() << "\n";
      return cli::kExitUsage;
    }
  }
  cli::PrintEffectiveOptions(app, quiet);
  // The run's config file: these options, unless they were read from it (taxi train wrote
  // it and launched this learner with --config <run>/config).
  if (learner.run_dir.empty()) {
    learner.run_dir = DefaultRunDir(options, std::chrono::system_clock::now());
    auto made = MakeRunDir(learner.run_dir, RunDirUse::kFresh);
    if (!made.ok()) {
      std::cerr << "taxi-learner: error: " << made.status().message() << "\n";
      return cli::kExitFailure;
    }
    learner.run_dir = *made;
  }
  const std::string config_file = app.get_config_ptr()->as<std::string>();
  std::error_code ignored;
  const bool config_is_the_runs =
      !config_file.empty() &&
      std::filesystem::equivalent(config_file, RunPaths{learner.run_dir}.config(), ignored);
  const std::string config_text =
      config_is_the_runs ? "" : RunConfigText(cli::EffectiveOptions(app));
  // Logs go to stderr: stdout carries only the report (one JSON object with --json).
  spdlog::set_default_logger(spdlog::stderr_color_mt("taxirl"));
  spdlog::set_level(spdlog::level::from_str(log_level));

  // Connections cost descriptors; a checkpoint write must never be the one that fails: the
  // limit is raised where it can be, and connections are capped below it (issue 11 row 7).
  ZmqServerOptions transport_options;
  if (Result<uint64_t> open_files = RaiseOpenFileLimit(kWantedOpenFiles); !open_files.ok()) {
    spdlog::warn(fmt::runtime("cannot raise the open-file limit: {}"),
                 open_files.status().message());
  } else if (*open_files <= 2 * kReservedFileDescriptors) {
    std::cerr << "taxi-learner: error: open-file limit " << *open_files << "; required more than "
              << 2 * kReservedFileDescriptors << " (ulimit -n)\n";
    return cli::kExitFailure;
  } else {
    transport_options.max_connections =
        static_cast<int>(std::min<uint64_t>(*open_files - kReservedFileDescriptors, INT32_MAX));
    if (*open_files < 4096) {
      spdlog::warn(fmt::runtime("open-file limit {}: at most {} connections (raise the hard "
                                "limit, ulimit -Hn, for more)"),
                   *open_files, transport_options.max_connections);
    }
  }
  // Frames a few times the run's largest push are refused before they are read (row 6).
  transport_options.max_message_bytes = *frame_limit;
  Result<ServerSecurity> security = LoadServerSecurity(learner.curve_key, learner.curve_allowed);
  if (!security.ok()) {
    std::cerr << "taxi-learner: error: " << security.status().message() << "\n";
    return cli::kExitUsage;
  }
  transport_options.security = *security;
  if (Status status = CheckPlainBind(learner.bind, *security,
                                     insecure ? PlainBind::kAllowed : PlainBind::kLocalOnly);
      !status.ok()) {
    std::cerr << "taxi-learner: error: " << status.message() << "\n";
    return cli::kExitUsage;
  }
  if (insecure && !security->server_keys) {
    spdlog::warn(fmt::runtime("--insecure: {} takes unauthenticated, unencrypted traffic; anyone "
                              "who reaches it can change the model or stop the run"),
                 learner.bind);
  }
  if (!options.checkpoint.empty()) {
    const ExistingCheckpoint existing =
        learner.resume || force ? ExistingCheckpoint::kReuse : ExistingCheckpoint::kRefuse;
    int removed = 0;
    if (Status status = PrepareCheckpointPath(options.checkpoint, existing, &removed);
        !status.ok()) {
      std::cerr << "taxi-learner: error: " << status.message() << "\n";
      return status.code() == Status::Code::kFailedPrecondition ? cli::kExitUsage
                                                                : cli::kExitFailure;
    }
    if (removed > 0) {
      spdlog::info(
          fmt::runtime("removed {} partial temporary file(s) of {} left by a killed writer"),
          removed, options.checkpoint);
    }
  }
  auto transport = BindZmqServer(learner.bind, transport_options);
  if (!transport.ok()) {
    std::cerr << "taxi-learner: error: " << transport.status().message() << "\n";
    return cli::kExitFailure;
  }
  auto service = LearnerService::Create(options, learner, std::move(*transport), config_text);
  if (!service.ok()) {
    std::cerr << "taxi-learner: error: " << service.status().message() << "\n";
    return cli::kExitFailure;
  }
  std::unique_ptr<Dashboard> dashboard;
  if (!http.empty()) {
    auto started = Dashboard::Start(dashboard_options, **service, cli::EffectiveOptions(app));
    if (!started.ok()) {
      std::cerr << "taxi-learner: error: " << started.status().message() << "\n";
      return cli::kExitFailure;
    }
    dashboard = std::move(*started);
    // On stderr whatever the log level: the tests and the launcher's user read the port here.
    std::fprintf(stderr, "taxi-learner: dashboard at %s\n", dashboard->url().c_str());
  }
  auto stats = (*service)->Run(stop_requested);
  dashboard.reset();
  if (!stats.ok()) {
    std::cerr << "taxi-learner: error: " << stats.status().message() << "\n";
    return cli::kExitFailure;
  }
  WriteReport(options, (*service)->trainer().trainer_options().description, *stats,
              json ? ReportFormat::kJson : ReportFormat::kText, std::cout);
  if (!json) {
    Eigen::VectorXf weights;
    (*service)->server().CopyWeights(&weights);
    std::cout << PolicyGrid(options, weights);
  }
  std::cout.flush();
  if (stats->stop_reason == kCannotLearn) {
    std::cerr << "taxi-learner: error: the run cannot learn: " << stats->stop_detail << "\n";
    return cli::kExitFailure;
  }
  return std::cout && stats->checkpoint_error.empty() ? cli::kExitOk : cli::kExitFailure;
}
